// Start-up recovery: closes every unclosed session as recovered, whatever state its files are in.
#include "facecap/session/recovery.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <optional>

#include "facecap/session/internal/files.hpp"
#include "facecap/session/internal/session_files.hpp"
#include "facecap/session/internal/yaml_lite.hpp"
#include "facecap/session/recorder.hpp"
#include "facecap/session/rows_file.hpp"
#include "facecap/session/session_id.hpp"

namespace facecap::session {

namespace fs = std::filesystem;
using internal::YamlNode;

namespace {

// The manifest's au_names if they can name frames.csv columns as rows_header writes them: a list of
// non-empty names without a comma, a quote or a line break.
std::optional<std::vector<std::string>> column_names(const YamlNode* list) {
    if (!list || list->kind != YamlNode::Kind::List) return std::nullopt;
    for (const std::string& name : list->list)
        if (name.empty() || name.find_first_of(",\"\r\n") != std::string::npos) return std::nullopt;
    return list->list;
}

// Copies the header and the valid rows of a damaged rows file into a fresh one and swaps it in; the
// original stays beside it as frames.csv.damaged.
bool rewrite_rows(const internal::Io& io, const fs::path& rows, const std::vector<std::string>& au_names,
                  std::vector<std::string>& notes) {
    std::string text = rows_header(au_names) + "\n";
    // Each row formatted again (the same text for a row of the current format; the timecode columns empty
    // for a row of a file from before them), so every line matches the new header.
    scan_rows_file(
        rows, [&](const FrameRow& row, std::string_view) { append_row(text, row, au_names.size()); },
        &au_names);
    fs::path damaged = rows;
    damaged += ".damaged";
    ::unlink(damaged.c_str());
    if (::link(rows.c_str(), damaged.c_str()) == 0) {
        notes.push_back("kept the damaged original as " + damaged.filename().string());
    }
    std::string problem;
    if (internal::atomic_write(io, rows, text, &problem) != 0) {
        notes.push_back("could not rewrite frames.csv: " + problem);
        return false;
    }
    notes.push_back("rewrote frames.csv with the valid rows only");
    return true;
}

// Appends lines to events.log, first ending a cut-off last line so every line stays whole.
bool append_events(const internal::Io& io, const fs::path& file, const std::vector<std::string>& lines) {
    internal::Fd fd(::open(file.c_str(), O_RDWR | O_CREAT | O_APPEND | O_CLOEXEC, 0644));
    if (!fd.valid()) return false;
    std::string text;
    struct stat st {};
    if (::fstat(fd.get(), &st) == 0 && st.st_size > 0) {
        char last = 0;
        if (::pread(fd.get(), &last, 1, st.st_size - 1) == 1 && last != '\n') text += '\n';
    }
    const std::int64_t real = internal::clock_ns(CLOCK_REALTIME), mono = internal::clock_ns(CLOCK_MONOTONIC);
    for (const auto& l : lines) text += internal::event_line(real, mono, l);
    return internal::write_all(io, fd.get(), text) == 0 && internal::fsync_fd(io, fd.get()) == 0;
}

// A training take's files (docs/sessions.md "Training takes"): training/frames.y4m (mono) and its index
// training/frames.csv are cut to the frames complete in both, so readers never see a half frame. Returns
// the number of frames kept (nothing when there is no training take to recover).
std::optional<std::uint64_t> recover_training(const internal::Io& io, const fs::path& dir,
                                              std::vector<std::string>& notes) {
    const fs::path y4m = dir / "training" / "frames.y4m", csv = dir / "training" / "frames.csv";
    std::error_code ec;
    if (!fs::exists(y4m, ec) || !fs::exists(csv, ec)) return std::nullopt;
    std::string index;
    if (!internal::read_file(csv, index, std::size_t{1} << 30)) return std::nullopt;
    const std::size_t header_end = index.find('\n');
    if (header_end == std::string::npos) return std::nullopt;
    std::vector<std::size_t> line_ends;  // offset after each complete index line
    for (std::size_t p = header_end + 1, q; (q = index.find('\n', p)) != std::string::npos; p = q + 1)
        line_ends.push_back(q + 1);
    std::string head;
    {
        std::FILE* f = std::fopen(y4m.c_str(), "rb");
        if (!f) return std::nullopt;
        char buf[256];
        const std::size_t n = std::fread(buf, 1, sizeof buf, f);
        std::fclose(f);
        head.assign(buf, n);
    }
    const std::size_t nl = head.find('\n');
    if (nl == std::string::npos || head.rfind("YUV4MPEG2 ", 0) != 0 ||
        head.substr(0, nl).find(" Cmono") == std::string::npos) {
        notes.push_back("training/frames.y4m: not a mono Y4M stream, left as it is");
        return std::nullopt;
    }
    long w = 0, h = 0;
    for (std::size_t p = 0; p < nl; ++p) {
        if (head[p] != ' ' || p + 1 >= nl) continue;
        if (head[p + 1] == 'W') w = std::strtol(head.c_str() + p + 2, nullptr, 10);
        if (head[p + 1] == 'H') h = std::strtol(head.c_str() + p + 2, nullptr, 10);
    }
    if (w <= 0 || h <= 0) return std::nullopt;
    const std::uint64_t frame_bytes = 6 + static_cast<std::uint64_t>(w) * static_cast<std::uint64_t>(h);
    const std::uint64_t size = fs::file_size(y4m, ec);
    if (ec) return std::nullopt;
    const std::uint64_t frames = size > nl + 1 ? (size - nl - 1) / frame_bytes : 0;
    const std::uint64_t keep = std::min<std::uint64_t>(frames, line_ends.size());
    const std::uint64_t y4m_keep = nl + 1 + keep * frame_bytes;
    const std::uint64_t csv_keep = keep == 0 ? header_end + 1 : line_ends[keep - 1];
    if (y4m_keep != size || csv_keep != index.size()) {
        const int e1 = y4m_keep != size ? internal::truncate_file(io, y4m, y4m_keep) : 0;
        const int e2 = csv_keep != index.size() ? internal::truncate_file(io, csv, csv_keep) : 0;
        notes.push_back("training take: kept " + std::to_string(keep) +
                        " frames complete in both training/frames.y4m (" + std::to_string(frames) +
                        " whole) and training/frames.csv (" + std::to_string(line_ends.size()) + " lines)" +
                        (e1 || e2 ? ", truncate failed: " + std::string(std::strerror(e1 ? e1 : e2)) : ""));
    }
    return keep;
}

// The manifest, or its complete temporary copy, as a map (empty when neither can be read); nullopt when the
// session is already closed or recovered, so there is nothing to do. Removes the unfinished temporary files
// and the space reserve, and keeps the folder's name as the session id.
std::optional<YamlNode> read_manifest(const fs::path& dir, RecoveredSession& out) {
    auto& notes = out.notes;
    const fs::path manifest_path = dir / internal::kManifestFile;
    fs::path manifest_tmp = manifest_path;
    manifest_tmp += ".tmp";
    std::string text;
    bool have_manifest = internal::read_file(manifest_path, text);
    internal::YamlParse mp = have_manifest ? internal::parse_yaml(text) : internal::YamlParse{};
    const std::string status = mp.root.get("status");
    if (mp.complete && (status == "closed" || status == "recovered")) return std::nullopt;
    if (!mp.complete) {
        // A crash while the manifest was first written can leave only its complete temporary copy.
        std::string tmp_text;
        if (internal::read_file(manifest_tmp, tmp_text)) {
            internal::YamlParse tp = internal::parse_yaml(tmp_text);
            if (tp.complete && tp.root.get("status") == "open") {
                mp = std::move(tp);
                notes.push_back("manifest.yaml" + std::string(have_manifest ? " damaged" : " missing") +
                                ": used the complete manifest.yaml.tmp");
                have_manifest = true;
            }
        }
    }
    if (!have_manifest) {
        out.manifest_damaged = true;
        notes.push_back("manifest.yaml missing: rebuilt from the other files");
    } else if (!mp.complete) {
        out.manifest_damaged = true;
        notes.push_back("manifest.yaml damaged (" + mp.problem +
                        "): kept what came before, rebuilt the rest");
    }
    for (const char* name : {"manifest.yaml.tmp", "summary.json.tmp", "frames.csv.tmp"}) {
        if (::unlink((dir / name).c_str()) == 0)
            notes.push_back("removed the unfinished " + std::string(name));
    }
    ::unlink((dir / internal::kReserveFile).c_str());  // free the reserved space for the writes below
    YamlNode manifest = std::move(mp.root);
    if (manifest.kind != YamlNode::Kind::Map) manifest = YamlNode::new_map();
    const std::string id = manifest.get("session_id");
    if (!id.empty() && id != out.session_id)
        notes.push_back("manifest names session " + id + ", folder is " + out.session_id +
                        ": kept the folder name");
    return manifest;
}

// Keeps every complete, valid row of frames.csv and cuts off or rewrites the rest (or creates the file);
// counts the kept rows in `tally`. Returns the AU column names the rows file now has.
std::vector<std::string> recover_rows(const internal::Io& io, const fs::path& dir,
                                      const std::optional<std::vector<std::string>>& manifest_aus,
                                      internal::RowTally& tally, RecoveredSession& out) {
    auto& notes = out.notes;
    const fs::path rows_path = dir / internal::kRowsFile;
    RowsScan scan = scan_rows_file(
        rows_path, [&](const FrameRow& row, std::string_view) { tally.add(row); },
        manifest_aus ? &*manifest_aus : nullptr);
    notes.insert(notes.end(), scan.notes.begin(), scan.notes.end());
    out.rows_kept = scan.rows;
    out.lines_dropped = scan.lines_dropped;
    out.bytes_dropped = scan.bytes_dropped;
    std::vector<std::string> au_names = scan.au_names;
    if (!scan.header_ok && manifest_aus) au_names = *manifest_aus;
    if (scan.file_found && (!scan.header_ok || scan.damage_before_end)) {
        if (!rewrite_rows(io, rows_path, au_names, notes)) out.ok = false;
    } else if (scan.file_found && scan.bytes_dropped > 0) {
        // Only damage after the last valid row (a cut-off line, damaged complete lines): cut it away.
        if (const int err = internal::truncate_file(io, rows_path, scan.valid_end); err == 0) {
            notes.push_back("cut frames.csv back to its last valid row (byte " +
                            std::to_string(scan.valid_end) + ")");
        } else {
            out.ok = false;
            notes.push_back(internal::errno_message(rows_path, "truncate failed", err));
        }
    } else if (!scan.file_found) {
        std::string problem;
        if (internal::atomic_write(io, rows_path, rows_header(au_names) + "\n", &problem) != 0) {
            out.ok = false;
            notes.push_back("could not create frames.csv: " + problem);
        } else {
            notes.push_back("created an empty frames.csv");
        }
    }
    return au_names;
}

// The manifest's stop and frames maps from the last recorded frame (nothing when no row survived).
void put_frames_in_manifest(YamlNode& manifest, const internal::RowTally& tally) {
    if (!tally.rows) return;
    YamlNode stop = YamlNode::new_map();
    stop.set("realtime_ns", YamlNode::integer(tally.last_real));
    stop.set("utc", YamlNode::str(format_utc(tally.last_real)));
    stop.set("mono_ns", YamlNode::integer(tally.last_mono));
    stop.set("source", YamlNode::str("last recorded frame"));
    manifest.set("stop", std::move(stop));
    manifest.set("frames", tally.frames_map());
}

// The manifest's recovery map: when, what was kept and dropped, and the notes.
YamlNode recovery_record(const RecoveredSession& out, std::int64_t now_real) {
    YamlNode rec = YamlNode::new_map();
    rec.set("realtime_ns", YamlNode::integer(now_real));
    rec.set("utc", YamlNode::str(format_utc(now_real)));
    rec.set("rows_kept", YamlNode::uinteger(out.rows_kept));
    rec.set("lines_dropped", YamlNode::uinteger(out.lines_dropped));
    rec.set("bytes_dropped", YamlNode::uinteger(out.bytes_dropped));
    rec.set("manifest_damaged", YamlNode::plain(out.manifest_damaged ? "true" : "false"));
    rec.set("notes", YamlNode::new_list(out.notes));
    return rec;
}

bool recover_dir(const fs::path& dir, RecoveredSession& out) {
    const internal::Io io = internal::Io::system();
    out = RecoveredSession{};
    out.dir = dir;
    out.session_id = dir.filename().string();
    auto& notes = out.notes;

    // The manifest decides whether there is anything to do.
    std::optional<YamlNode> read = read_manifest(dir, out);
    if (!read) return false;
    YamlNode& manifest = *read;

    // Rows. A damaged header leaves the AU columns unknown: the manifest's au_names give them, if they can
    // name columns (a damaged manifest's name may hold a comma or a quote and write a header that reads back
    // as other columns: found by fuzz_recovery).
    internal::RowTally tally;
    const std::optional<std::vector<std::string>> manifest_aus = column_names(manifest.find("au_names"));
    const std::vector<std::string> au_names = recover_rows(io, dir, manifest_aus, tally, out);
    const std::optional<std::uint64_t> training_frames = recover_training(io, dir, notes);

    // Summary from what survived.
    Summary& s = out.summary;
    s.session_id = out.session_id;
    s.status = "recovered";
    tally.fill(s);
    s.transports = internal::read_transports(dir / internal::kTransportsFile, notes);

    const std::int64_t now_real = internal::clock_ns(CLOCK_REALTIME);
    std::vector<std::string> events = notes;
    events.push_back("session recovered: kept " + std::to_string(out.rows_kept) + " rows, dropped " +
                     std::to_string(out.lines_dropped) + " damaged lines and " +
                     std::to_string(out.bytes_dropped) + " bytes of frames.csv");
    if (!append_events(io, dir / internal::kEventsFile, events)) {
        out.ok = false;
        notes.push_back("could not append to events.log");
    }

    std::string problem;
    s.files_ok = true;
    if (internal::atomic_write(io, dir / internal::kSummaryFile, summary_json(s), &problem) != 0) {
        s.files_ok = false;
        notes.push_back(problem);
    }

    if (!manifest.find("format")) manifest.set("format", YamlNode::plain("1"));
    manifest.set("session_id", YamlNode::str(out.session_id));
    manifest.set("status", YamlNode::plain("recovered"));
    if (!manifest_aus) manifest.set("au_names", YamlNode::new_list(au_names));
    put_frames_in_manifest(manifest, tally);
    if (training_frames) {
        // What the take's folder holds now, whatever the crashed writer had (or had not) written.
        YamlNode* t = manifest.find("training");
        if (!t || t->kind != YamlNode::Kind::Map) t = &manifest.set("training", YamlNode::new_map());
        t->set("frames", YamlNode::uinteger(*training_frames));
    }
    put_summary_in_manifest(manifest, s);
    manifest.set("recovery", recovery_record(out, now_real));
    if (s.files_ok &&
        internal::atomic_write(io, dir / internal::kManifestFile, internal::emit_yaml(manifest), &problem) != 0) {
        s.files_ok = false;  // still open: tried again at the next start
        notes.push_back(problem);
    }
    if (!s.files_ok) out.ok = false;
    return true;
}

}  // namespace

bool recover_session_dir(const fs::path& dir, RecoveredSession& out) noexcept {
    try {
        return recover_dir(dir, out);
    } catch (const std::exception& e) {
        out.ok = false;
        try {
            out.notes.push_back(std::string("recovery stopped: ") + e.what());
        } catch (...) {
        }
        return true;
    } catch (...) {
        out.ok = false;
        return true;
    }
}

std::vector<RecoveredSession> recover_sessions(
    const fs::path& sessions_root, const std::function<void(std::string_view line)>& log) noexcept {
    std::vector<RecoveredSession> done;
    auto say = [&](const std::string& line) {
        if (!log) return;
        try {
            log(line);
        } catch (...) {
        }
    };
    try {
        std::error_code ec;
        if (!fs::exists(sessions_root, ec)) return done;
        std::vector<fs::path> dirs;
        for (auto it = fs::directory_iterator(sessions_root, ec); !ec && it != fs::directory_iterator();
             it.increment(ec)) {
            std::error_code ec2;
            if (!it->is_directory(ec2)) continue;
            const fs::path& p = it->path();
            bool looks_like_session = parse_session_id(p.filename().string()).has_value() ||
                                      fs::exists(p / internal::kManifestFile, ec2) ||
                                      fs::exists(p / internal::kRowsFile, ec2);
            if (looks_like_session) dirs.push_back(p);
        }
        if (ec) say(sessions_root.string() + ": cannot list all sessions: " + ec.message());
        std::sort(dirs.begin(), dirs.end());
        for (const auto& dir : dirs) {
            RecoveredSession r;
            if (!recover_session_dir(dir, r)) continue;
            say("session " + r.session_id + " recovered: " + std::to_string(r.rows_kept) + " rows kept, " +
                std::to_string(r.lines_dropped) + " damaged lines and " + std::to_string(r.bytes_dropped) +
                " bytes dropped" + (r.ok ? "" : " (files not all written; retried at next start)"));
            for (const auto& n : r.notes) say("  " + r.session_id + ": " + n);
            done.push_back(std::move(r));
        }
    } catch (const std::exception& e) {
        say(std::string("session recovery stopped: ") + e.what());
    } catch (...) {
        say("session recovery stopped");
    }
    return done;
}

}  // namespace facecap::session
