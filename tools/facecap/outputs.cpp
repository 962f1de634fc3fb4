// Output files shared by the host commands.
#include "outputs.hpp"

#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace facecap::tools {

std::FILE* open_for_write(const std::filesystem::path& path) {
    std::FILE* f = std::fopen(path.c_str(), "wb");
    if (!f) throw std::runtime_error(path.string() + ": cannot create (" + std::strerror(errno) + ")");
    return f;
}

VerticesCsv::VerticesCsv(const std::filesystem::path& path, int vertex_count) : f_(open_for_write(path)), n_(vertex_count) {
    std::fputs("image", f_);
    for (int i = 0; i < n_; ++i) std::fprintf(f_, ",v%dx,v%dy", i, i);
    std::fputc('\n', f_);
}

VerticesCsv::~VerticesCsv() { std::fclose(f_); }

void VerticesCsv::row(const std::string& stem, const Eigen::Matrix2Xd* v) {
    std::fputs(stem.c_str(), f_);
    for (int i = 0; i < n_; ++i) {
        if (v) std::fprintf(f_, ",%.3f,%.3f", (*v)(0, i), (*v)(1, i));
        else std::fputs(",,", f_);
    }
    std::fputc('\n', f_);
}

}  // namespace facecap::tools
