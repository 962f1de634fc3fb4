// SessionRecorder: crash-safe, append-only recording of one take into SESSIONS/<session-id>/.
#pragma once

#include <sys/types.h>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "facecap/session/latency.hpp"
#include "facecap/session/types.hpp"

namespace facecap::session {

// Optional writer of the luma frames themselves (the app wraps hal's Y4M or JPEG writer in one).
class FrameWriter {
  public:
    virtual ~FrameWriter() = default;
    // Called once by open_new when the session folder exists; creates its files there and returns the
    // name (relative to the folder) that the manifest records as frames_file. May throw: no take starts.
    virtual std::string begin(const std::filesystem::path& session_dir) = 0;
    // One luma frame (stride in bytes). False on failure (disk full): the recorder then fails. No throw.
    virtual bool write(std::uint64_t seq, const std::uint8_t* luma, int width, int height, int stride) = 0;
    // Makes everything written so far durable; called at each recorder sync. False on failure.
    virtual bool sync() = 0;
    // Completes the file; called by close(). False on failure.
    virtual bool finish() = 0;
    // The frame with its capture times (CLOCK_MONOTONIC / CLOCK_REALTIME); default: write().
    virtual bool write_timed(std::uint64_t seq, std::int64_t /*mono_ns*/, std::int64_t /*real_ns*/,
                             const std::uint8_t* luma, int width, int height, int stride) {
        return write(seq, luma, width, height, stride);
    }
    // Why the last write, sync or finish failed ("" = no detail); the recorder's error() quotes it.
    virtual std::string error() const { return {}; }
    // A map the writer describes its files with in manifest.yaml (written at open, rewritten at close);
    // name "" = none. Values made only of digits are written as numbers, the others as strings.
    virtual std::string manifest_section() const { return {}; }
    virtual std::vector<std::pair<std::string, std::string>> manifest_values() const { return {}; }
};

struct RecorderOptions {
    // Clocks for event stamps and close times; default CLOCK_MONOTONIC / CLOCK_REALTIME.
    std::function<std::int64_t()> mono_clock;
    std::function<std::int64_t()> real_clock;
    // fsync policy: when this many rows are unsynced, or the oldest unsynced row was captured this long
    // before the current one (capture time, FrameRow::mono_ns); sync_if_due() applies the time rule too.
    std::uint32_t sync_every_frames = 25;
    std::int64_t sync_every_ns = 1'000'000'000;
    // Refuse to start a take (SessionError) when the folder's file system has less free space than this.
    std::uint64_t min_free_bytes = 0;
    // Bytes written to a `reserve` file at start and deleted when recording fails or closes, so the final
    // manifest and summary still fit on a full disk. 0 disables.
    std::uint64_t reserve_bytes = 64 * 1024;
    // Called after each successful fsync of the rows file: every row up to last_seq is durable.
    std::function<void(std::uint64_t last_seq, std::uint64_t rows_synced)> on_sync;
    std::shared_ptr<FrameWriter> frame_writer;  // optional luma frames
    // System call seams for fault injection in tests; same contracts as write(2) / fsync(2).
    std::function<ssize_t(int fd, const void* data, std::size_t size)> write_fn;
    std::function<int(int fd)> fsync_fn;
};

// Records one session. Not thread-safe: call from one thread (the app's recording or tracking thread).
// Rows go to the kernel with write(2) on every append, so a killed process loses none; fsync follows the
// policy above, so a power loss loses at most the rows after the last fsync. append() blocks for the
// fsync at sync points (milliseconds on an SD card); run it off the capture thread if that matters.
// After a write error the recorder fails: append() and event() keep returning at once without
// throwing, failed() is true, error() says which file and why, and close() still writes the manifest.
class SessionRecorder {
  public:
    // Creates <sessions_root>/<session-id>/ (and sessions_root) and starts the take. The id comes from
    // next_session_id(sessions_root, info.unit, info.start_real_ns). Throws SessionError naming the path
    // and the problem (not writable, too little free space, invalid unit or AU name).
    static SessionRecorder open_new(const std::filesystem::path& sessions_root, SessionInfo info,
                                    RecorderOptions options = {});

    SessionRecorder(SessionRecorder&&) noexcept;
    SessionRecorder& operator=(SessionRecorder&&) noexcept;
    ~SessionRecorder();  // closes the session if close() was not called

    const std::string& id() const;
    const std::filesystem::path& dir() const;
    std::uint64_t free_bytes_at_start() const;  // free space reported before the take (also in manifest)

    // One frame row. Never throws; ignored once failed() or closed.
    void append(const FrameRow& row) noexcept;
    // Luma frame for the FrameWriter (no-op without one). Never throws.
    void append_luma(std::uint64_t seq, const std::uint8_t* luma, int width, int height, int stride) noexcept;
    // The same with the frame's capture times (FrameWriter::write_timed).
    void append_luma(std::uint64_t seq, std::int64_t mono_ns, std::int64_t real_ns, const std::uint8_t* luma,
                     int width, int height, int stride) noexcept;
    // One line in events.log (newlines in text are escaped). Never throws.
    void event(std::string_view text) noexcept;
    // Latest counters of one transport; persisted at the next sync, reported in the summary.
    void set_transport_counters(const std::string& name, std::uint64_t sent, std::uint64_t lost) noexcept;

    // fsync rows, events and transport counters now. False once failed.
    bool sync() noexcept;
    // Applies the time rule without a new frame (call it from an idle loop). True if it synced.
    bool sync_if_due(std::int64_t now_mono_ns) noexcept;

    // Ends the take: syncs, writes summary.json, then manifest.yaml with status closed (atomic rename: the
    // commit point). `extra` adds numeric keys to summary.json (names [a-z0-9_], not a standard key).
    // Never throws; Summary::files_ok says whether everything reached the disk. Idempotent.
    Summary close(const std::vector<std::pair<std::string, double>>& extra = {}) noexcept;

    bool failed() const;
    std::string error() const;
    bool closed() const;
    // Seq of the last row known durable (after an fsync); nullopt before the first sync.
    std::optional<std::uint64_t> last_synced_seq() const;
    std::uint64_t rows_written() const;       // rows handed to the kernel
    std::uint64_t rows_synced() const;        // rows made durable
    std::uint64_t rows_not_recorded() const;  // rows refused after a failure
    std::uint64_t images_written() const;
    const LatencyStats& latency() const;

  private:
    struct Impl;
    explicit SessionRecorder(std::unique_ptr<Impl> impl);
    std::unique_ptr<Impl> impl_;
};

// Free space in bytes for an unprivileged writer (statvfs f_bavail * f_frsize) of the file system holding
// `path` (an existing file or folder). Throws SessionError naming the path when it cannot be queried.
std::uint64_t free_disk_bytes(const std::filesystem::path& path);

// summary.json text for a summary (keys in docs/sessions.md).
std::string summary_json(const Summary& summary);

}  // namespace facecap::session
