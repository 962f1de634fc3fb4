// Landmark files (.pts FGNet/iBUG 68 points, .asf IMM 58 points) and the semantic point table of points.yaml.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

namespace facecap::tracker {

enum class Markup { Fgnet68, Ibug68, Imm58 };

std::optional<Markup> parse_markup(std::string_view name);  // "fgnet68", "ibug68", "imm58"
const char* markup_name(Markup m);
int markup_point_count(Markup m);

struct Landmarks {
    Markup markup = Markup::Fgnet68;
    std::vector<Eigen::Vector2d> points;  // image pixels, (0,0) = centre of the top-left pixel
};

// .pts ("version: 1", "n_points: N", "{", N lines "x y", "}"); throws InputError naming file/line/problem.
Landmarks read_pts(const std::filesystem::path& path, Markup markup = Markup::Fgnet68);
Landmarks parse_pts(std::string_view text, const std::string& source, Markup markup = Markup::Fgnet68);
void write_pts(const std::filesystem::path& path, const Landmarks& lm);
// .asf (IMM): relative coordinates scaled by the image size (pixel = rel * size).
Landmarks read_asf(const std::filesystem::path& path, int image_width, int image_height);
Landmarks parse_asf(std::string_view text, const std::string& source, int image_width, int image_height);
// The points must belong to an image of that size: each within half an image of its border, and spread
// (RMS distance from their centroid at least 1 px, so a fit has a scale). Throws InputError naming the point.
void check_landmarks(const Landmarks& lm, const std::string& source, int image_width, int image_height);

// One semantic point of ../shared/eval/points.yaml: its index in each markup (-1 = none) and its
// CANDIDE-3 vertex, or the mean of several vertices (pupils: the iris box corners).
struct SemanticPoint {
    const char* name;
    int fgnet68, ibug68, imm58;
    std::vector<int> candide3;  // one vertex, or several whose mean is the point; empty = none
    bool scored;                // part of the error measure (has fgnet68 and a single candide3 vertex)
};
const std::vector<SemanticPoint>& semantic_points();
int markup_index(const SemanticPoint& p, Markup m);

}  // namespace facecap::tracker
