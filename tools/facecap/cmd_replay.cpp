// `facecap replay --session DIR`: re-tracks a take recorded by facecapd (record.frames) with the daemon's own
// tracking stage, the session's model and tracker settings, and compares every frame with the session's
// frames.csv bit for bit (docs/daemon.md, "Replaying a take on the host").
#include <algorithm>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <optional>

#include "commands.hpp"
#include "facecap/session/rows_file.hpp"
#include "facecap/tracker/bundle.hpp"
#include "facecap/tracker/error.hpp"
#include "recorded_take.hpp"
#include "tracking_stage.hpp"

namespace facecap::tools {
namespace fs = std::filesystem;

namespace {

struct Options {
    std::string session, model, out;
    int show = 10;
};

template <typename T>
bool same_bits(T a, T b) {
    if (std::isnan(a) && std::isnan(b)) return true;  // both empty fields
    return std::bit_cast<std::conditional_t<sizeof(T) == 8, std::uint64_t, std::uint32_t>>(a) ==
           std::bit_cast<std::conditional_t<sizeof(T) == 8, std::uint64_t, std::uint32_t>>(b);
}

template <typename T>
std::string text(T v) {
    if (std::isnan(v)) return "(empty)";
    char buf[64];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    return std::string(buf, r.ptr);
}

struct Difference {
    std::string field, session, replay;
};

// The first field (in frames.csv's column order) whose value differs; nullopt when all are identical.
std::optional<Difference> compare(const session::FrameRow& s, const session::FrameRow& r,
                                  const std::vector<std::string>& au_names) {
    if (s.state != r.state) return Difference{"state", std::to_string(static_cast<unsigned>(s.state)), std::to_string(static_cast<unsigned>(r.state))};
    if (s.view != r.view) return Difference{"view", std::to_string(s.view), std::to_string(r.view)};
    const std::pair<const char*, std::pair<double, double>> pose[] = {
        {"rx", {s.rx, r.rx}}, {"ry", {s.ry, r.ry}}, {"rz", {s.rz, r.rz}},
        {"scale", {s.scale, r.scale}}, {"tx", {s.tx, r.tx}}, {"ty", {s.ty, r.ty}}};
    for (const auto& [name, v] : pose)
        if (!same_bits(v.first, v.second)) return Difference{name, text(v.first), text(v.second)};
    for (std::size_t k = 0; k < au_names.size(); ++k) {
        const float a = k < s.au.size() ? s.au[k] : NAN, b = k < r.au.size() ? r.au[k] : NAN;
        if (!same_bits(a, b)) return Difference{au_names[k], text(a), text(b)};
    }
    if (!same_bits(s.residual, r.residual)) return Difference{"residual", text(s.residual), text(r.residual)};
    if (s.iterations != r.iterations)
        return Difference{"iterations", std::to_string(s.iterations), std::to_string(r.iterations)};
    return std::nullopt;
}

struct Tally {
    std::uint64_t rows = 0, recorded = 0, compared = 0, identical = 0, dropped = 0, not_recorded = 0, no_row = 0;
    std::vector<std::string> lines;  // the first differing frames and problems, as printed
    std::optional<std::string> first_difference;
};

std::string frame_name(const session::FrameRow& r) {
    return "seq " + std::to_string(r.seq) + (r.stem.empty() ? "" : " (" + r.stem + ")");
}

void note(Tally& t, const Options& o, std::string line) {
    if (static_cast<int>(t.lines.size()) < o.show) t.lines.push_back(std::move(line));
}

// One recorded frame: tracked as the unit did and, when it has a row, compared with it.
void replay_frame(daemon::TrackingStage& stage, const cv::Mat& luma, const session::FrameRow* row,
                  std::uint64_t seq, const std::vector<std::string>& au_names, const Options& o, Tally& t,
                  std::ofstream& report) {
    session::FrameRow mine;
    mine.seq = seq;
    std::vector<double> params;
    downstream::ParamPacket packet;
    stage.track(luma, mine, params, packet);
    if (!row) {
        ++t.no_row;
        note(t, o, "seq " + std::to_string(seq) + ": in the recording, no row in frames.csv (tracked, not compared)");
        if (report) report << seq << ",,no_row,,,\n";
        return;
    }
    ++t.compared;
    const std::optional<Difference> d = compare(*row, mine, au_names);
    if (!d) {
        ++t.identical;
        if (report) report << seq << ',' << row->stem << ",identical,,,\n";
        return;
    }
    const std::string line = frame_name(*row) + ": " + d->field + " differs: session " + d->session + ", replay " +
                             d->replay;
    if (!t.first_difference) t.first_difference = line;
    note(t, o, line);
    if (report) report << seq << ',' << row->stem << ",differs," << d->field << ',' << d->session << ',' << d->replay << '\n';
}

Tally replay_take(RecordedFrames& frames, const std::vector<session::FrameRow>& rows, daemon::TrackingStage& stage,
                  const std::vector<std::string>& au_names, const Options& o) {
    Tally t;
    t.rows = rows.size();
    std::ofstream report;
    if (!o.out.empty()) {
        report.open(o.out);
        if (!report) throw std::runtime_error(o.out + ": cannot write");
        report << "seq,stem,result,field,session,replay\n";
    }
    stage.begin_take();
    const auto& seqs = frames.seqs();
    std::size_t f = 0, r = 0;
    cv::Mat luma;
    bool frames_end = false;  // a cut recording: the frames after the cut are missing
    for (;;) {
        const bool have_f = !frames_end && f < seqs.size(), have_r = r < rows.size();
        if (!have_f && !have_r) break;
        if (have_f && (!have_r || seqs[f] <= rows[r].seq)) {
            if (!frames.next(seqs[f], luma)) {
                frames_end = true;
                continue;
            }
            const session::FrameRow* row = have_r && rows[r].seq == seqs[f] ? &rows[r++] : nullptr;
            ++t.recorded;
            replay_frame(stage, luma, row, seqs[f++], au_names, o, t, report);
            continue;
        }
        const session::FrameRow& row = rows[r++];
        if (row.state == session::FrameState::Dropped) {
            ++t.dropped;  // dropped on the unit before tracking: the tracker never saw it, nor does the replay
            if (report) report << row.seq << ',' << row.stem << ",dropped,,,\n";
            continue;
        }
        ++t.not_recorded;
        note(t, o, frame_name(row) + ": tracked on the unit, its image was not recorded (the frames after it may differ)");
        if (report) report << row.seq << ',' << row.stem << ",not_recorded,,,\n";
    }
    return t;
}

int run(const Options& o) {
    const fs::path dir(o.session);
    const Manifest m = read_manifest(dir);
    if (m.tracker.empty())
        throw std::runtime_error(m.file.string() +
                                 ": no tracker map (a facecapd before replay support recorded it): " +
                                 "the tracker settings are unknown");
    session::RowsScan scan;
    const std::vector<session::FrameRow> rows = session::read_rows_file(dir / m.root.get("rows_file", "frames.csv"), &scan);
    if (!scan.file_found) throw std::runtime_error((dir / "frames.csv").string() + ": missing");
    const auto bundle = load_session_model(o.model, m);
    const daemon::TrackingOptions options = daemon::tracking_from_manifest(m.tracker);
    daemon::TrackingStage stage(*bundle, options);
    if (stage.au_names() != scan.au_names)
        throw std::runtime_error((dir / "frames.csv").string() + ": its AU columns are not the model's");
    RecordedFrames frames(dir, m, rows);
    std::printf("replay of %s: model %s (crc32 %s), tracker %s, init %s\n", m.id.c_str(),
                value_of(m.model_info, "name").c_str(), value_of(m.model_info, "crc32").c_str(),
                value_of(m.tracker, "kind").c_str(), options.init.text().c_str());
    const Tally t = replay_take(frames, rows, stage, scan.au_names, o);
    std::printf("frames: %llu recorded in %s, %llu rows in frames.csv\n", static_cast<unsigned long long>(t.recorded),
                m.frames_file.c_str(), static_cast<unsigned long long>(t.rows));
    if (!frames.note().empty()) std::printf("note: %s\n", frames.note().c_str());
    if (!frames.cut().empty()) std::printf("note: %s: %s\n", m.frames_file.c_str(), frames.cut().c_str());
    if (scan.lines_dropped)
        std::printf("note: frames.csv: %llu damaged lines skipped\n", static_cast<unsigned long long>(scan.lines_dropped));
    std::printf("identical: %llu/%llu frames compared\n", static_cast<unsigned long long>(t.identical),
                static_cast<unsigned long long>(t.compared));
    std::printf("dropped on the unit: %llu rows (state 3, never tracked: skipped)\n",
                static_cast<unsigned long long>(t.dropped));
    std::printf("not recorded: %llu tracked rows without an image\n", static_cast<unsigned long long>(t.not_recorded));
    std::printf("no row: %llu recorded frames without a row\n", static_cast<unsigned long long>(t.no_row));
    if (t.first_difference) std::printf("first difference: %s\n", t.first_difference->c_str());
    for (const auto& l : t.lines) std::printf("  %s\n", l.c_str());
    return t.compared > 0 && t.identical == t.compared ? 0 : 1;
}

}  // namespace

void register_replay(CLI::App& app, std::function<int()>& action) {
    auto o = std::make_shared<Options>();
    auto* c = app.add_subcommand("replay", "Re-track a recorded session (record.frames) and compare it with its frames.csv");
    c->add_option("--session", o->session, "session folder recorded by facecapd")->required();
    c->add_option("--model", o->model, "the session's model, when it is not at the manifest's path (CRC-32 checked)");
    c->add_option("--out", o->out, "per-frame report CSV: seq,stem,result,field,session,replay");
    c->add_option("--show", o->show, "differing frames and problems listed")->default_val(10)->check(CLI::NonNegativeNumber);
    c->callback([o, &action] { action = [o] { return run(*o); }; });
}

}  // namespace facecap::tools
