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
    // Pushes the rows so far to the file (an interrupted run keeps them); throws when the write failed.
    void flush();

private:
    std::filesystem::path path_;
    std::FILE* f_;
    int n_;
};

// The `created` date of a bundle written now (ISO 8601 UTC): SOURCE_DATE_EPOCH (seconds since 1970, the
// reproducible-builds convention) when set, else the current time. Throws naming SOURCE_DATE_EPOCH when it is
// not a number.
std::string creation_date();

// Opens a file for writing or throws std::runtime_error naming it.
std::FILE* open_for_write(const std::filesystem::path& path);

}  // namespace facecap::tools
