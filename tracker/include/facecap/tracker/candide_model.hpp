// The CANDIDE-3 wireframe model: mean shape, surfaces, animation and shape units, read from a .wfm file.
#pragma once

#include <array>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

namespace facecap::tracker {

// One column of S or A: sparse per-vertex displacements, in model units per unit of the parameter.
struct DeformationUnit {
    std::string name;  // first comment line before the unit in the file, e.g. "AUV11 Jaw drop (AU26/27)"
    std::string key;   // short identifier used in CSV headers: "AUV11", "FAP3_open_jaw", "Head_height"
    struct Displacement {
        int vertex;
        Eigen::Vector3d delta;
    };
    std::vector<Displacement> displacements;
};

using Triangle = std::array<int, 3>;

class CandideModel {
public:
    // Reads and validates a .wfm file; throws InputError naming the file, line and problem.
    static CandideModel load(const std::filesystem::path& path);
    // Parses .wfm text; `source` names the input in error messages.
    static CandideModel parse(std::string_view text, const std::string& source);

    std::string version;                    // from the "# Candide-x.y.z" header, empty if absent
    std::vector<Eigen::Vector3d> vertices;  // mean shape g-bar, model units, +x = subject's left, +y up, +z out
    std::vector<Triangle> faces;            // vertex indices, file order
    std::vector<DeformationUnit> animation_units;  // file order is canonical everywhere
    std::vector<DeformationUnit> shape_units;

    int vertex_count() const { return static_cast<int>(vertices.size()); }
    int face_count() const { return static_cast<int>(faces.size()); }

    // Index of the animation/shape unit whose key equals `key`; -1 if none.
    int animation_unit_index(std::string_view key) const;
    int shape_unit_index(std::string_view key) const;
};

// Makes the short key for a unit from its comment line (see DeformationUnit::key).
std::string unit_key_from_name(std::string_view name);

}  // namespace facecap::tracker
