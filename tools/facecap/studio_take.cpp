// `facecap studio --track` / `--session`: reading a tracked take for review.
#include "studio_take.hpp"

#include <cmath>
#include <map>
#include <set>
#include <stdexcept>

#include "facecap/session/rows_file.hpp"
#include "facecap/tracker/tracker.hpp"
#include "recorded_take.hpp"
#include "track_plot.hpp"

namespace facecap::tools::studio {
namespace fs = std::filesystem;
namespace ft = facecap::tracker;

namespace {

std::string join(const std::vector<std::string>& v) {
    std::string s;
    for (const auto& x : v) s += (s.empty() ? "" : ",") + x;
    return s;
}

std::vector<std::string> au_keys(const ft::ModelBundle& b) {
    std::vector<std::string> keys;
    for (int i : b.selection.indices())
        keys.push_back(b.model.animation_units[static_cast<std::size_t>(i)].key);
    return keys;
}

// The relative residual as the tracker gives it (the overlay's quality): the residual over the view's error
// coefficient times its training residual, 1 = as on the training images.
void set_fit(TakeFrame& f, const ft::ModelBundle& b, int view, double residual) {
    f.view = view;
    f.residual = residual;
    if (view < 0 || static_cast<std::size_t>(view) >= b.views.size()) return;
    const ft::ViewModel& v = b.views[static_cast<std::size_t>(view)];
    if (v.cx * v.train_residual > 0) f.relative = residual / (v.cx * v.train_residual);
}

// A frames.csv state as params.csv names it: the tracked states by the tracker's names (FrameState's first
// three values are TrackState's), the others as in sessions.md.
std::string state_name(FrameState s) {
    if (s <= FrameState::Recovering) return ft::to_string(static_cast<ft::TrackState>(s));
    return s == FrameState::Dropped ? "dropped" : "not_tracked";
}

}  // namespace

bool is_safe_stem(const std::string& stem) {
    if (stem.empty() || stem.size() > 100 || stem[0] == '.') return false;
    for (char c : stem)
        if (!std::isalnum(static_cast<unsigned char>(c)) && c != '_' && c != '-' && c != '.') return false;
    return true;
}

Take load_track_take(const fs::path& track, const fs::path& sequence, const std::string& model) {
    if (model.empty())
        throw std::invalid_argument("--track needs --model: the bundle the take was tracked with");
    Take take;
    take.kind = "track";
    take.path = track;
    take.model = model;
    take.bundle = std::make_shared<const ft::ModelBundle>(ft::load_bundle(model));
    const ft::ModelBundle& b = *take.bundle;
    const fs::path csv = track / "params.csv";
    const TrackTable t = read_track_table(csv);
    const std::vector<std::string> want = au_keys(b);
    const std::vector<std::string> have(t.names.begin() + std::min<std::ptrdiff_t>(6, std::ssize(t.names)),
                                        t.names.end());
    if (have != want)
        throw std::runtime_error(csv.string() + ": AU columns " + join(have) + " are not the bundle's " +
                                 join(want) + " (" + model + "): give the model the take was tracked with");
    take.sequence = Sequence::open(sequence, FrameSelection{});
    std::map<std::string, const SequenceItem*> by_stem;
    for (const auto& it : take.sequence.items()) by_stem[it.stem] = &it;
    for (std::size_t i = 0; i < t.stems.size(); ++i) {
        const auto it = by_stem.find(t.stems[i]);
        if (it == by_stem.end())
            throw std::runtime_error(csv.string() + ":" + std::to_string(i + 2) + ": frame " + t.stems[i] +
                                     " is not in " + sequence.string() +
                                     " (give the sequence the take was tracked on)");
        TakeFrame f;
        f.item = *it->second;
        f.seq = i;
        f.state = t.states[i];
        if (std::isfinite(t.params[0][i])) {
            ft::FaceParams p;
            p.pose.rx = t.params[0][i];
            p.pose.ry = t.params[1][i];
            p.pose.rz = t.params[2][i];
            p.pose.scale = t.params[3][i];
            p.pose.tx = t.params[4][i];
            p.pose.ty = t.params[5][i];
            for (std::size_t k = 6; k < t.params.size(); ++k) p.alpha.push_back(t.params[k][i]);
            f.params = p;
            set_fit(f, b, std::isfinite(t.view[i]) ? static_cast<int>(t.view[i]) : -1, t.residual[i]);
        }
        take.frames.push_back(std::move(f));
    }
    return take;
}

Take load_session_take(const fs::path& session, const std::string& model) {
    const Manifest m = read_manifest(session);
    Take take;
    take.kind = "session";
    take.path = session;
    take.model = model.empty() ? m.model : model;
    take.bundle = load_session_model(model, m);
    const ft::ModelBundle& b = *take.bundle;
    const fs::path rows_path = session / m.root.get("rows_file", "frames.csv");
    session::RowsScan scan;
    const std::vector<session::FrameRow> rows = session::read_rows_file(rows_path, &scan);
    if (!scan.file_found) throw std::runtime_error(rows_path.string() + ": missing");
    if (!scan.header_ok) throw std::runtime_error(rows_path.string() + ":1: not a frames.csv header");
    if (scan.au_names != au_keys(b))
        throw std::runtime_error(rows_path.string() + ": AU columns " + join(scan.au_names) +
                                 " are not the bundle's " + join(au_keys(b)) +
                                 " (another model; give it with --model)");
    std::map<std::uint64_t, const session::FrameRow*> by_seq;
    for (const auto& r : rows) by_seq[r.seq] = &r;
    const RecordedFrames recorded(session, m, rows);
    take.sequence = Sequence::open(recorded.path(), FrameSelection{});
    // The recorded frames with their seq: a Y4M's k-th frame is the index's k-th, a JPEG's seq its file name.
    std::vector<std::pair<std::uint64_t, SequenceItem>> frames;
    const auto& items = take.sequence.items();
    if (take.sequence.is_y4m()) {
        for (std::size_t k = 0; k < items.size() && k < recorded.seqs().size(); ++k)
            frames.emplace_back(recorded.seqs()[k], items[k]);
        if (items.size() < recorded.seqs().size())
            take.note = recorded.path().string() + ": " + std::to_string(items.size()) + " of " +
                        std::to_string(recorded.seqs().size()) + " indexed frames are in the file";
    } else {
        for (const auto& it : items)
            if (!it.stem.empty() && it.stem.find_first_not_of("0123456789") == std::string::npos)
                frames.emplace_back(std::stoull(it.stem), it);
    }
    std::set<std::string> used;
    for (const auto& [seq, item] : frames) {
        TakeFrame f;
        f.item = item;
        f.seq = seq;
        const auto r = by_seq.find(f.seq);
        const session::FrameRow* row = r == by_seq.end() ? nullptr : r->second;
        // The frame's stem: the row's source frame name (host-sim's file names), else the session and seq.
        std::string stem = row && is_safe_stem(row->stem) ? row->stem : std::string();
        if (stem.empty() || used.count(stem)) {
            char buf[48];
            std::snprintf(buf, sizeof buf, "_%08llu", static_cast<unsigned long long>(f.seq));
            stem = (is_safe_stem(m.id) ? m.id : std::string("take")) + buf;
        }
        used.insert(stem);
        f.item.stem = stem;
        f.state = row ? state_name(row->state) : "no_row";
        if (row &&
            (row->state == FrameState::Tracking || row->state == FrameState::Lost ||
             row->state == FrameState::Recovering) &&
            std::isfinite(row->rx)) {
            ft::FaceParams p;
            p.pose.rx = row->rx;
            p.pose.ry = row->ry;
            p.pose.rz = row->rz;
            p.pose.scale = row->scale;
            p.pose.tx = row->tx;
            p.pose.ty = row->ty;
            p.alpha.assign(row->au.begin(), row->au.end());
            f.params = p;
            set_fit(f, b, row->view, row->residual);
        }
        take.frames.push_back(std::move(f));
    }
    if (take.frames.empty()) throw std::runtime_error(recorded.path().string() + ": no recorded frames");
    return take;
}

}  // namespace facecap::tools::studio
