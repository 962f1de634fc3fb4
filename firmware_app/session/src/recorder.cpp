// SessionRecorder: crash-safe, append-only recording of one take into SESSIONS/<session-id>/.
#include "facecap/session/recorder.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <ctime>
#include <set>

#include "facecap/session/internal/files.hpp"
#include "facecap/session/internal/session_files.hpp"
#include "facecap/session/internal/yaml_lite.hpp"
#include "facecap/session/rows_file.hpp"
#include "facecap/session/session_id.hpp"

namespace facecap::session {

namespace fs = std::filesystem;
using internal::YamlNode;

namespace {

bool valid_au_name(const std::string& n) {
    if (n.empty() || n.size() > 32) return false;
    for (char c : n) {
        bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
                  c == '.' || c == '-';
        if (!ok) return false;
    }
    return true;
}

bool valid_extra_key(const std::string& k) {
    static const std::set<std::string> reserved = {
        "session_id",     "status",      "frames_captured",   "frames_tracked",
        "frames_dropped", "fps",         "latency_ms_p50",    "latency_ms_p99",
        "transports",     "frames_lost", "frames_recovering", "latency_samples",
        "error",          "frames_not_tracked"};
    if (k.empty() || k.size() > 64 || reserved.count(k)) return false;
    for (char c : k)
        if (!((c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_')) return false;
    return true;
}

// SessionInfo::sections: names [a-z0-9_]+ that no standard manifest key has, keys not empty.
void check_sections(const SessionInfo& info) {
    static const std::set<std::string> standard = {
        "format",  "session_id",  "status",   "unit",       "board",      "kind",  "model",
        "model_info", "camera",   "take",     "au_names",   "rows_file",  "frames_file", "start",
        "free_disk_bytes", "fsync", "stop",   "frames",     "frames_not_recorded", "images_written",
        "counters", "transports", "error",    "recovery",   "training",   "recording"};
    for (const auto& [name, values] : info.sections) {
        const bool ok = !name.empty() && std::all_of(name.begin(), name.end(), [](char c) {
            return (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_';
        });
        if (!ok || standard.count(name))
            throw SessionError("session: manifest section '" + name + "' must be [a-z0-9_]+ and not a standard key");
        for (const auto& kv : values)
            if (kv.first.empty()) throw SessionError("session: manifest section '" + name + "' has an empty key");
    }
}

// A new take's description: unit and AU names, camera setting names and manifest sections.
void check_info(const SessionInfo& info) {
    if (!valid_unit_name(info.unit))
        throw SessionError("session: unit name '" + info.unit + "' must be 1-32 characters of A-Z a-z 0-9 _");
    std::set<std::string> seen;
    for (const auto& n : info.au_names) {
        if (!valid_au_name(n))
            throw SessionError("session: AU name '" + n + "' must be 1-32 characters of A-Z a-z 0-9 _ . -");
        if (!seen.insert(n).second) throw SessionError("session: AU name '" + n + "' appears twice");
    }
    for (const auto& [k, v] : info.camera)
        if (k.empty()) throw SessionError("session: camera setting with an empty name");
    check_sections(info);
}

// Name/value pairs as a manifest map of strings.
template <class Pairs>
YamlNode string_map(const Pairs& pairs) {
    YamlNode map = YamlNode::new_map();
    for (const auto& [k, v] : pairs) map.set(k, YamlNode::str(v));
    return map;
}

void json_number(std::string& out, double v) {
    if (!std::isfinite(v)) {
        out += "null";
        return;
    }
    char buf[64];
    auto r = std::to_chars(buf, buf + sizeof buf, v);
    out.append(buf, r.ptr);
}

}  // namespace

std::uint64_t free_disk_bytes(const fs::path& path) {
    struct statvfs st {};
    if (::statvfs(path.c_str(), &st) != 0)
        throw SessionError(internal::errno_message(path, "cannot query free disk space", errno));
    return static_cast<std::uint64_t>(st.f_bavail) * static_cast<std::uint64_t>(st.f_frsize);
}

std::string summary_json(const Summary& s) {
    std::string j = "{\n";
    auto key = [&](std::string_view k) {
        j += "  \"";
        j += k;
        j += "\": ";
    };
    auto uint_field = [&](std::string_view k, std::uint64_t v) {
        key(k);
        j += std::to_string(v);
        j += ",\n";
    };
    auto real_field = [&](std::string_view k, double v) {
        key(k);
        json_number(j, v);
        j += ",\n";
    };
    key("session_id");
    j += internal::quote_string(s.session_id) + ",\n";
    key("status");
    j += internal::quote_string(s.status) + ",\n";
    uint_field("frames_captured", s.frames_captured);
    uint_field("frames_tracked", s.frames_tracked);
    uint_field("frames_dropped", s.frames_dropped);
    if (s.frames_not_tracked) uint_field("frames_not_tracked", s.frames_not_tracked);
    real_field("fps", s.fps);
    real_field("latency_ms_p50", s.latency_ms_p50);
    real_field("latency_ms_p99", s.latency_ms_p99);
    key("transports");
    j += "{";
    bool first = true;
    for (const auto& [name, c] : s.transports) {
        j += first ? "\n    " : ",\n    ";
        first = false;
        j += internal::quote_string(name) + ": {\"sent\": " + std::to_string(c.sent) +
             ", \"lost\": " + std::to_string(c.lost) + "}";
    }
    j += first ? "},\n" : "\n  },\n";
    uint_field("frames_lost", s.frames_lost);
    uint_field("frames_recovering", s.frames_recovering);
    uint_field("latency_samples", s.latency_samples);
    if (s.timecode_rows) {  // rows whose timecode repeats or skips one (docs/daemon.md, "Timecode")
        uint_field("timecode_repeated", s.timecode_repeated);
        uint_field("timecode_skipped", s.timecode_skipped);
    }
    for (const auto& [k, v] : s.extra) real_field(k, v);
    for (const auto& [k, v] : s.extra_text) {
        key(k);
        j += internal::quote_string(v) + ",\n";
    }
    key("error");
    j += internal::quote_string(s.error);
    j += "\n}\n";
    return j;
}

struct SessionRecorder::Impl {
    RecorderOptions opt;
    internal::Io io;
    SessionInfo info;
    std::string id;
    fs::path dir;
    YamlNode manifest;
    internal::Fd rows_fd, events_fd, transports_fd;
    std::uint64_t rows_offset = 0;  // rows file size after the last complete row
    std::string line;
    internal::RowTally tally;
    std::uint64_t rows_written = 0, rows_synced = 0, rows_not_recorded = 0, images = 0;
    std::uint64_t last_written_seq = 0;
    std::optional<std::uint64_t> last_synced_seq;
    std::uint32_t unsynced_rows = 0;
    std::uint64_t unsynced_images = 0;
    bool have_sync_time = false;
    std::int64_t last_sync_mono = 0;  // capture time (or sync_if_due time) of the last sync
    bool events_dirty = false;
    std::map<std::string, TransportCounters> transports;
    std::set<std::string> transports_dirty;
    bool failed = false;
    std::string error;
    bool closed = false;
    std::uint64_t free_at_start = 0;
    bool au_mismatch_noted = false;
    bool reserve_present = false;
    Summary final_summary;

    std::int64_t now_mono() const { return opt.mono_clock ? opt.mono_clock() : internal::clock_ns(CLOCK_MONOTONIC); }
    std::int64_t now_real() const { return opt.real_clock ? opt.real_clock() : internal::clock_ns(CLOCK_REALTIME); }

    void release_reserve() {
        if (!reserve_present) return;
        ::unlink((dir / internal::kReserveFile).c_str());
        reserve_present = false;
    }

    // Writes an event line; false on failure (the caller decides whether that fails the recorder).
    int write_event(std::string_view text) {
        if (!events_fd.valid()) return EBADF;
        std::string l = internal::event_line(now_real(), now_mono(), text);
        int err = internal::write_all(io, events_fd.get(), l);
        if (err == 0) events_dirty = true;
        return err;
    }

    void fail(std::string message) {
        if (failed) return;
        failed = true;
        error = std::move(message);
        release_reserve();  // room for the error event, the manifest and the summary
        if (write_event("recording failed: " + error) == 0) internal::fsync_fd(io, events_fd.get());
    }

    bool do_sync(std::int64_t sync_mono) {
        if (failed) return false;
        if (!transports_dirty.empty()) {
            std::string text;
            const std::int64_t mono = now_mono();
            for (const auto& name : transports_dirty)
                text += internal::transport_line(mono, name, transports[name]);
            transports_dirty.clear();
            if (int err = internal::write_all(io, transports_fd.get(), text)) {
                fail(internal::errno_message(dir / internal::kTransportsFile, "write failed", err));
                return false;
            }
            if (int err = internal::fsync_fd(io, transports_fd.get())) {
                fail(internal::errno_message(dir / internal::kTransportsFile, "fsync failed", err));
                return false;
            }
        }
        if (unsynced_rows > 0) {
            if (int err = internal::fsync_fd(io, rows_fd.get())) {
                fail(internal::errno_message(dir / internal::kRowsFile, "fsync failed", err));
                return false;
            }
        }
        if (events_dirty) {
            if (int err = internal::fsync_fd(io, events_fd.get())) {
                fail(internal::errno_message(dir / internal::kEventsFile, "fsync failed", err));
                return false;
            }
            events_dirty = false;
        }
        if (unsynced_images > 0 && opt.frame_writer) {
            if (!opt.frame_writer->sync()) {
                const std::string why = opt.frame_writer->error();
                fail(why.empty() ? "frame writer: sync failed" : why);
                return false;
            }
            unsynced_images = 0;
        }
        have_sync_time = true;
        last_sync_mono = sync_mono;
        if (unsynced_rows > 0) {
            unsynced_rows = 0;
            rows_synced = rows_written;
            last_synced_seq = last_written_seq;
            if (opt.on_sync) opt.on_sync(last_written_seq, rows_synced);
        }
        return true;
    }

    void append(const FrameRow& row) {
        if (closed || failed) {
            ++rows_not_recorded;
            return;
        }
        const std::size_t au_count = info.au_names.size();
        if (row.au.size() != au_count && !au_mismatch_noted) {
            au_mismatch_noted = true;
            write_event("frame " + std::to_string(row.seq) + " has " + std::to_string(row.au.size()) +
                        " AU values for " + std::to_string(au_count) +
                        " AU columns (extra dropped, missing empty)");
        }
        line.clear();
        append_row(line, row, au_count);
        if (int err = internal::write_all(io, rows_fd.get(), line)) {
            // Cut a partly written row off again so the file ends on a complete row.
            if (::ftruncate(rows_fd.get(), static_cast<off_t>(rows_offset)) != 0) {
                // Nothing more to do: recovery drops an unterminated last line anyway.
            }
            ++rows_not_recorded;
            fail(internal::errno_message(dir / internal::kRowsFile, "write failed", err));
            return;
        }
        rows_offset += line.size();
        ++rows_written;
        last_written_seq = row.seq;
        tally.add(row);
        ++unsynced_rows;
        if (!have_sync_time) {
            have_sync_time = true;
            last_sync_mono = row.mono_ns;
        }
        if (unsynced_rows >= opt.sync_every_frames || row.mono_ns - last_sync_mono >= opt.sync_every_ns)
            do_sync(row.mono_ns);
    }

    // The FrameWriter's own manifest map (FrameWriter::manifest_section).
    void put_writer_section() {
        if (!opt.frame_writer) return;
        const std::string name = opt.frame_writer->manifest_section();
        if (name.empty()) return;
        YamlNode sec = YamlNode::new_map();
        for (const auto& [k, v] : opt.frame_writer->manifest_values()) {
            const bool digits = !v.empty() && v.size() < 19 &&
                                std::all_of(v.begin(), v.end(), [](char c) { return c >= '0' && c <= '9'; });
            sec.set(k, digits ? YamlNode::uinteger(std::stoull(v)) : YamlNode::str(v));
        }
        manifest.set(name, std::move(sec));
    }

    // The take's folder under `root`: a fresh session id (another writer may take one at the same time).
    void make_dir(const fs::path& root) {
        for (int attempt = 0;; ++attempt) {
            id = next_session_id(root, info.unit, info.start_real_ns);
            dir = root / id;
            if (::mkdir(dir.c_str(), 0755) == 0) return;
            if (errno != EEXIST || attempt >= 100)
                throw SessionError(internal::errno_message(dir, "cannot create the session folder", errno));
        }
    }

    internal::Fd create(const char* name) const {
        internal::Fd fd(::open((dir / name).c_str(), O_WRONLY | O_CREAT | O_EXCL | O_APPEND | O_CLOEXEC, 0644));
        if (!fd.valid()) throw SessionError(internal::errno_message(dir / name, "cannot create", errno));
        return fd;
    }
    void put(const internal::Fd& fd, const char* name, std::string_view text) const {
        if (int err = internal::write_all(io, fd.get(), text))
            throw SessionError(internal::errno_message(dir / name, "write failed", err));
        if (int err = internal::fsync_fd(io, fd.get()))
            throw SessionError(internal::errno_message(dir / name, "fsync failed", err));
    }

    // The space reserve that lets a take close when the disk fills up.
    void write_reserve() {
        if (opt.reserve_bytes == 0) return;
        internal::Fd fd = create(internal::kReserveFile);
        reserve_present = true;
        const std::string zeros(64 * 1024, '\0');
        for (std::uint64_t left = opt.reserve_bytes; left > 0;) {
            std::size_t n = static_cast<std::size_t>(std::min<std::uint64_t>(left, zeros.size()));
            put(fd, internal::kReserveFile, std::string_view(zeros).substr(0, n));
            left -= n;
        }
    }

    // The manifest of an open take (docs/sessions.md "manifest.yaml").
    void build_manifest(const std::string& frames_file) {
        YamlNode& m = manifest;
        m = YamlNode::new_map();
        m.set("format", YamlNode::plain("1"));
        m.set("session_id", YamlNode::str(id));
        m.set("status", YamlNode::plain("open"));
        m.set("unit", YamlNode::str(info.unit));
        m.set("board", YamlNode::str(info.board));
        m.set("kind", YamlNode::plain(info.kind == "training" ? "training" : "track"));
        m.set("model", YamlNode::str(info.model));
        if (!info.model_info.empty()) m.set("model_info", string_map(info.model_info));
        m.set("camera", string_map(info.camera));
        for (const auto& [name, values] : info.sections) m.set(name, string_map(values));
        YamlNode take = YamlNode::new_map();
        take.set("scene", YamlNode::str(info.take.scene));
        take.set("take", YamlNode::str(info.take.take));
        take.set("actor", YamlNode::str(info.take.actor));
        m.set("take", std::move(take));
        m.set("au_names", YamlNode::new_list(info.au_names));
        m.set("rows_file", YamlNode::str(internal::kRowsFile));
        m.set("frames_file", YamlNode::str(frames_file));
        YamlNode start = YamlNode::new_map();
        start.set("realtime_ns", YamlNode::integer(info.start_real_ns));
        start.set("utc", YamlNode::str(format_utc(info.start_real_ns)));
        start.set("mono_ns", YamlNode::integer(info.start_mono_ns));
        m.set("start", std::move(start));
        m.set("free_disk_bytes", YamlNode::uinteger(free_at_start));
        YamlNode policy = YamlNode::new_map();
        policy.set("every_frames", YamlNode::uinteger(opt.sync_every_frames));
        policy.set("every_ns", YamlNode::integer(opt.sync_every_ns));
        m.set("fsync", std::move(policy));
        put_writer_section();
    }

    // Everything of a new take on disk and synced: reserve, frames file, manifest, rows/events/transports
    // files with their headers, the folder entries.
    void write_opening_files(const fs::path& root) {
        write_reserve();
        std::string frames_file;
        if (opt.frame_writer) frames_file = opt.frame_writer->begin(dir);
        build_manifest(frames_file);
        std::string problem;
        if (internal::atomic_write(io, dir / internal::kManifestFile, internal::emit_yaml(manifest), &problem) != 0)
            throw SessionError(problem);

        rows_fd = create(internal::kRowsFile);
        const std::string header = rows_header(info.au_names) + "\n";
        put(rows_fd, internal::kRowsFile, header);
        rows_offset = header.size();

        events_fd = create(internal::kEventsFile);
        const std::string opened = "session open " + id + ": board=" + info.board + " model=" + info.model +
                                   " free_disk_bytes=" + std::to_string(free_at_start) +
                                   " scene=" + info.take.scene + " take=" + info.take.take +
                                   " actor=" + info.take.actor;
        put(events_fd, internal::kEventsFile, internal::event_line(now_real(), now_mono(), opened));

        transports_fd = create(internal::kTransportsFile);
        put(transports_fd, internal::kTransportsFile, std::string(internal::kTransportsHeader) + "\n");

        if (int err = internal::fsync_dir(dir))
            throw SessionError(internal::errno_message(dir, "fsync of folder failed", err));
        if (int err = internal::fsync_dir(root))
            throw SessionError(internal::errno_message(root, "fsync of folder failed", err));
    }

    Summary close(const std::vector<std::pair<std::string, double>>& extra) {
        Summary s;
        s.session_id = id;
        s.status = "closed";
        do_sync(tally.rows ? tally.last_mono : now_mono());
        if (opt.frame_writer && !opt.frame_writer->finish() && !failed) {
            const std::string why = opt.frame_writer->error();
            fail(why.empty() ? "frame writer: finishing the file failed" : why);
        }
        put_writer_section();
        for (const auto& [k, v] : extra) {
            if (valid_extra_key(k)) {
                s.extra.emplace_back(k, v);
            } else {
                write_event("summary: extra key '" + k + "' ignored (needs [a-z0-9_] and no standard name)");
            }
        }
        for (const auto& [k, v] : info.summary_text)
            if (valid_extra_key(k)) s.extra_text.emplace_back(k, v);
        tally.fill(s);
        s.transports = transports;
        s.error = error;
        write_event("session closed: " + std::to_string(s.frames_captured) + " frames, " +
                    std::to_string(rows_not_recorded) + " not recorded" +
                    (failed ? ", error: " + error : ""));
        if (events_fd.valid()) internal::fsync_fd(io, events_fd.get());
        release_reserve();

        std::string problem;
        s.files_ok = true;
        if (internal::atomic_write(io, dir / internal::kSummaryFile, summary_json(s), &problem) != 0) {
            s.files_ok = false;
            if (error.empty()) error = problem;
        }
        const std::int64_t stop_real = now_real(), stop_mono = now_mono();
        manifest.set("status", YamlNode::plain("closed"));
        YamlNode stop = YamlNode::new_map();
        stop.set("realtime_ns", YamlNode::integer(stop_real));
        stop.set("utc", YamlNode::str(format_utc(stop_real)));
        stop.set("mono_ns", YamlNode::integer(stop_mono));
        manifest.set("stop", std::move(stop));
        if (tally.rows) manifest.set("frames", tally.frames_map());
        manifest.set("frames_not_recorded", YamlNode::uinteger(rows_not_recorded));
        manifest.set("images_written", YamlNode::uinteger(images));
        put_summary_in_manifest(manifest, s);
        if (s.files_ok && internal::atomic_write(io, dir / internal::kManifestFile,
                                                 internal::emit_yaml(manifest), &problem) != 0) {
            s.files_ok = false;  // the manifest still says open: the next start recovers the session
        }
        if (!s.files_ok && s.error.empty()) s.error = problem;
        rows_fd.reset();
        events_fd.reset();
        transports_fd.reset();
        closed = true;
        return s;
    }
};

SessionRecorder::SessionRecorder(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
SessionRecorder::SessionRecorder(SessionRecorder&&) noexcept = default;
SessionRecorder& SessionRecorder::operator=(SessionRecorder&& o) noexcept {
    if (this != &o) {
        if (impl_ && !impl_->closed) close();
        impl_ = std::move(o.impl_);
    }
    return *this;
}
SessionRecorder::~SessionRecorder() {
    if (impl_ && !impl_->closed) close();
}

SessionRecorder SessionRecorder::open_new(const fs::path& sessions_root, SessionInfo info,
                                          RecorderOptions options) {
    check_info(info);
    if (options.sync_every_frames == 0) options.sync_every_frames = 1;

    auto impl = std::make_unique<Impl>();
    impl->opt = std::move(options);
    impl->io = internal::Io::system();
    if (impl->opt.write_fn) impl->io.write = impl->opt.write_fn;
    if (impl->opt.fsync_fn) impl->io.fsync = impl->opt.fsync_fn;
    if (info.start_real_ns == 0) info.start_real_ns = impl->now_real();
    if (info.start_mono_ns == 0) info.start_mono_ns = impl->now_mono();

    std::error_code ec;
    fs::create_directories(sessions_root, ec);
    if (ec)
        throw SessionError(sessions_root.string() + ": cannot create the sessions folder: " + ec.message());
    impl->free_at_start = free_disk_bytes(sessions_root);
    if (impl->free_at_start < impl->opt.min_free_bytes)
        throw SessionError(sessions_root.string() + ": only " + std::to_string(impl->free_at_start) +
                           " bytes free, a take needs at least " + std::to_string(impl->opt.min_free_bytes));
    impl->info = std::move(info);
    impl->make_dir(sessions_root);
    try {
        impl->write_opening_files(sessions_root);
    } catch (...) {
        // A take that never started leaves nothing behind for recovery to find.
        impl->rows_fd.reset();
        impl->events_fd.reset();
        impl->transports_fd.reset();
        impl->closed = true;
        fs::remove_all(impl->dir, ec);
        throw;
    }
    return SessionRecorder(std::move(impl));
}

const std::string& SessionRecorder::id() const {
    return impl_->id;
}
const fs::path& SessionRecorder::dir() const {
    return impl_->dir;
}
std::uint64_t SessionRecorder::free_bytes_at_start() const {
    return impl_->free_at_start;
}

void SessionRecorder::append(const FrameRow& row) noexcept {
    try {
        impl_->append(row);
    } catch (...) {
        impl_->fail("append: out of memory");
    }
}

void SessionRecorder::append_luma(std::uint64_t seq, const std::uint8_t* luma, int width, int height,
                                  int stride) noexcept {
    append_luma(seq, 0, 0, luma, width, height, stride);
}

void SessionRecorder::append_luma(std::uint64_t seq, std::int64_t mono_ns, std::int64_t real_ns,
                                  const std::uint8_t* luma, int width, int height, int stride) noexcept {
    Impl& r = *impl_;
    if (!r.opt.frame_writer || r.failed || r.closed) return;
    bool ok = false;
    try {
        ok = r.opt.frame_writer->write_timed(seq, mono_ns, real_ns, luma, width, height, stride);
    } catch (...) {
        ok = false;
    }
    if (!ok) {
        std::string why;
        try {
            why = r.opt.frame_writer->error();
        } catch (...) {
        }
        r.fail(why.empty() ? "frame writer: writing frame " + std::to_string(seq) + " failed" : why);
        return;
    }
    ++r.images;
    ++r.unsynced_images;
}

void SessionRecorder::event(std::string_view text) noexcept {
    Impl& r = *impl_;
    if (r.closed) return;
    try {
        int err = r.write_event(text);
        if (err != 0 && !r.failed)
            r.fail(internal::errno_message(r.dir / internal::kEventsFile, "write failed", err));
    } catch (...) {
        r.fail("event: out of memory");
    }
}

void SessionRecorder::set_transport_counters(const std::string& name, std::uint64_t sent,
                                             std::uint64_t lost) noexcept {
    Impl& r = *impl_;
    if (r.closed) return;
    try {
        TransportCounters c{sent, lost};
        auto [it, inserted] = r.transports.try_emplace(name, c);
        if (inserted || it->second != c) {
            it->second = c;
            r.transports_dirty.insert(name);
        }
    } catch (...) {
        r.fail("transport counters: out of memory");
    }
}

bool SessionRecorder::sync() noexcept {
    Impl& r = *impl_;
    if (r.closed) return false;
    try {
        return r.do_sync(r.tally.rows ? r.tally.last_mono : r.last_sync_mono);
    } catch (...) {
        r.fail("sync: out of memory");
        return false;
    }
}

bool SessionRecorder::sync_if_due(std::int64_t now_mono_ns) noexcept {
    Impl& r = *impl_;
    if (r.closed || r.failed) return false;
    bool pending =
        r.unsynced_rows > 0 || r.events_dirty || !r.transports_dirty.empty() || r.unsynced_images > 0;
    if (!pending) return false;
    if (r.have_sync_time && now_mono_ns - r.last_sync_mono < r.opt.sync_every_ns) return false;
    try {
        return r.do_sync(now_mono_ns);
    } catch (...) {
        r.fail("sync: out of memory");
        return false;
    }
}

Summary SessionRecorder::close(const std::vector<std::pair<std::string, double>>& extra) noexcept {
    Impl& r = *impl_;
    if (r.closed) return r.final_summary;
    try {
        r.final_summary = r.close(extra);
    } catch (...) {
        r.closed = true;
        r.final_summary.session_id = r.id;
        r.final_summary.status = "closed";
        r.final_summary.files_ok = false;
        r.final_summary.error = "close: out of memory";
    }
    return r.final_summary;
}

bool SessionRecorder::failed() const {
    return impl_->failed;
}
std::string SessionRecorder::error() const {
    return impl_->error;
}
bool SessionRecorder::closed() const {
    return impl_->closed;
}
std::optional<std::uint64_t> SessionRecorder::last_synced_seq() const {
    return impl_->last_synced_seq;
}
std::uint64_t SessionRecorder::rows_written() const {
    return impl_->rows_written;
}
std::uint64_t SessionRecorder::rows_synced() const {
    return impl_->rows_synced;
}
std::uint64_t SessionRecorder::rows_not_recorded() const {
    return impl_->rows_not_recorded;
}
std::uint64_t SessionRecorder::images_written() const {
    return impl_->images;
}
const LatencyStats& SessionRecorder::latency() const {
    return impl_->tally.latency;
}

}  // namespace facecap::session
