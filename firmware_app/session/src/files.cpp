// File helpers of the recorder: owned descriptors, complete writes, atomic replace, directory fsync.
#include "facecap/session/internal/files.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fstream>

namespace facecap::session::internal {

Io Io::system() {
    Io io;
    io.write = [](int fd, const void* data, std::size_t size) { return ::write(fd, data, size); };
    io.fsync = [](int fd) { return ::fsync(fd); };
    return io;
}

Fd& Fd::operator=(Fd&& o) noexcept {
    if (this != &o) {
        reset();
        fd_ = o.release();
    }
    return *this;
}

int Fd::release() {
    int fd = fd_;
    fd_ = -1;
    return fd;
}

void Fd::reset() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
}

int write_all(const Io& io, int fd, std::string_view data) {
    std::size_t done = 0;
    while (done < data.size()) {
        ssize_t n = io.write(fd, data.data() + done, data.size() - done);
        if (n < 0) {
            if (errno == EINTR) continue;
            return errno != 0 ? errno : EIO;
        }
        if (n == 0) return ENOSPC;  // write(2) returning 0 for a non-empty buffer: treat as no space
        done += static_cast<std::size_t>(n);
    }
    return 0;
}

int fsync_fd(const Io& io, int fd) {
    for (;;) {
        if (io.fsync(fd) == 0) return 0;
        if (errno != EINTR) return errno != 0 ? errno : EIO;
    }
}

int fsync_dir(const std::filesystem::path& dir) {
    Fd fd(::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC));
    if (!fd.valid()) return errno;
    if (::fsync(fd.get()) != 0) return errno;
    return 0;
}

int atomic_write(const Io& io, const std::filesystem::path& file, std::string_view content,
                 std::string* problem) {
    std::filesystem::path tmp = file;
    tmp += ".tmp";
    auto fail = [&](std::string_view what, int err) {
        if (problem) *problem = errno_message(tmp, what, err);
        ::unlink(tmp.c_str());
        return err;
    };
    Fd fd(::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644));
    if (!fd.valid()) return fail("create failed", errno);
    if (int err = write_all(io, fd.get(), content)) return fail("write failed", err);
    if (int err = fsync_fd(io, fd.get())) return fail("fsync failed", err);
    fd.reset();
    if (::rename(tmp.c_str(), file.c_str()) != 0) return fail("rename failed", errno);
    if (int err = fsync_dir(file.parent_path().empty() ? "." : file.parent_path())) {
        if (problem) *problem = errno_message(file.parent_path(), "fsync of folder failed", err);
        return err;
    }
    return 0;
}

bool read_file(const std::filesystem::path& file, std::string& out, std::size_t max_bytes) {
    std::ifstream in(file, std::ios::binary);
    if (!in) return false;
    out.clear();
    char buf[65536];
    while (in && out.size() < max_bytes) {
        in.read(buf, static_cast<std::streamsize>(std::min(sizeof buf, max_bytes - out.size())));
        out.append(buf, static_cast<std::size_t>(in.gcount()));
    }
    return !in.bad();
}

std::string errno_message(const std::filesystem::path& file, std::string_view what, int err) {
    std::string msg = file.string();
    msg += ": ";
    msg += what;
    msg += ": ";
    msg += std::strerror(err);
    return msg;
}

int truncate_file(const Io& io, const std::filesystem::path& file, std::uint64_t size) {
    if (::truncate(file.c_str(), static_cast<off_t>(size)) != 0) return errno;
    Fd fd(::open(file.c_str(), O_WRONLY | O_CLOEXEC));
    if (fd.valid()) fsync_fd(io, fd.get());
    return 0;
}

std::int64_t clock_ns(clockid_t id) {
    timespec ts{};
    clock_gettime(id, &ts);
    return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

}  // namespace facecap::session::internal
