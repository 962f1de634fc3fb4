// Output files shared by the host commands: vertices.csv (the evaluation contract) and small helpers.
#pragma once

#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace facecap::tools {

// vertices.csv: header "image,v0x,v0y,...,v112x,v112y", one row per frame; empty fields for a frame with no fit.
class VerticesCsv {
public:
    VerticesCsv(const std::filesystem::path& path, int vertex_count);
    ~VerticesCsv();
    VerticesCsv(const VerticesCsv&) = delete;
    VerticesCsv& operator=(const VerticesCsv&) = delete;
    void row(const std::string& stem, const Eigen::Matrix2Xd* vertices);

private:
    std::FILE* f_;
    int n_;
};

// Opens a file for writing or throws std::runtime_error naming it.
std::FILE* open_for_write(const std::filesystem::path& path);

}  // namespace facecap::tools
