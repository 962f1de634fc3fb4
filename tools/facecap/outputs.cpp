// Output files shared by the host commands.
#include "outputs.hpp"

#include <cerrno>
#include <charconv>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <stdexcept>

namespace facecap::tools {

std::string creation_date() {
    std::time_t t = std::time(nullptr);
    if (const char* v = std::getenv("SOURCE_DATE_EPOCH"); v && *v) {
        long long secs = 0;
        const char* end = v + std::strlen(v);
        const auto [p, ec] = std::from_chars(v, end, secs);
        if (ec != std::errc() || p != end || secs < 0 || secs > 253402300799LL)
            throw std::runtime_error(std::string("SOURCE_DATE_EPOCH: '") + v +
                                     "' is not a number of seconds since 1970 (0 .. 253402300799)");
        t = static_cast<std::time_t>(secs);
    }
    std::tm tm{};
    gmtime_r(&t, &tm);
    char buf[32];
    std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
    return buf;
}

std::FILE* open_for_write(const std::filesystem::path& path) {
    std::FILE* f = std::fopen(path.c_str(), "wb");
    if (!f) throw std::runtime_error(path.string() + ": cannot create (" + std::strerror(errno) + ")");
    return f;
}

VerticesCsv::VerticesCsv(const std::filesystem::path& path, int vertex_count)
    : path_(path), f_(open_for_write(path)), n_(vertex_count) {
    std::fputs("image", f_);
    for (int i = 0; i < n_; ++i) std::fprintf(f_, ",v%dx,v%dy", i, i);
    std::fputc('\n', f_);
}

VerticesCsv::~VerticesCsv() { std::fclose(f_); }

void VerticesCsv::flush() {
    if (std::fflush(f_) != 0) throw std::runtime_error(path_.string() + ": write failed (" + std::strerror(errno) + ")");
}

void VerticesCsv::row(const std::string& stem, const Eigen::Matrix2Xd* v) {
    std::fputs(stem.c_str(), f_);
    for (int i = 0; i < n_; ++i) {
        if (v) std::fprintf(f_, ",%.3f,%.3f", (*v)(0, i), (*v)(1, i));
        else std::fputs(",,", f_);
    }
    std::fputc('\n', f_);
}

}  // namespace facecap::tools
