// File helpers of the recorder: owned descriptors, complete writes, atomic replace, directory fsync.
#pragma once

#include <sys/types.h>
#include <time.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <string_view>

namespace facecap::session::internal {

// System call seams (same contracts as write(2) and fsync(2)); tests inject failures through them.
struct Io {
    std::function<ssize_t(int fd, const void* data, std::size_t size)> write;
    std::function<int(int fd)> fsync;
    static Io system();
};

// Owns a file descriptor.
class Fd {
  public:
    Fd() = default;
    explicit Fd(int fd) : fd_(fd) {}
    Fd(Fd&& o) noexcept : fd_(o.release()) {}
    Fd& operator=(Fd&& o) noexcept;
    Fd(const Fd&) = delete;
    Fd& operator=(const Fd&) = delete;
    ~Fd() { reset(); }
    int get() const { return fd_; }
    bool valid() const { return fd_ >= 0; }
    int release();
    void reset();

  private:
    int fd_ = -1;
};

// Writes every byte (retrying short writes and EINTR). Returns 0 or the errno of the failure.
int write_all(const Io& io, int fd, std::string_view data);

// fsync with EINTR retry. Returns 0 or errno.
int fsync_fd(const Io& io, int fd);

// Opens a directory and fsyncs it, so renames and new entries in it are durable. Returns 0 or errno.
int fsync_dir(const std::filesystem::path& dir);

// Replaces `file` atomically: writes `file`.tmp, fsyncs it, renames it over `file`, fsyncs the folder.
// Returns 0 or errno; `*problem` says which step failed.
int atomic_write(const Io& io, const std::filesystem::path& file, std::string_view content,
                 std::string* problem);

// Reads a whole file (at most max_bytes). False if it cannot be opened or read.
bool read_file(const std::filesystem::path& file, std::string& out, std::size_t max_bytes = 16u << 20);

// Cuts `file` to `size` bytes and fsyncs it. Returns 0 or the errno of the truncate (a failed fsync after a
// successful truncate is not reported: the cut is in the kernel either way).
int truncate_file(const Io& io, const std::filesystem::path& file, std::uint64_t size);

// The clock `id` (CLOCK_MONOTONIC, CLOCK_REALTIME) in ns.
std::int64_t clock_ns(clockid_t id);

// "<file>: <what>: <strerror(err)>".
std::string errno_message(const std::filesystem::path& file, std::string_view what, int err);

}  // namespace facecap::session::internal
