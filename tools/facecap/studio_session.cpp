// `facecap studio`: frames, fits, the technician's points, saving and training.
#include "studio_session.hpp"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "facecap/hal/image_io.hpp"
#include "facecap/tracker/model_name.hpp"
#include "facecap/tracker/enrol.hpp"
#include "facecap/tracker/error.hpp"
#include "facecap/tracker/gsa.hpp"
#include "facecap/tracker/landmarks.hpp"
#include "facecap/tracker/landmark_check.hpp"
#include "facecap/tracker/training.hpp"
#include "outputs.hpp"

extern char** environ;

namespace facecap::tools::studio {
namespace fs = std::filesystem;
namespace ft = facecap::tracker;

namespace {

constexpr double kMaxRelative = 60.0;   // an automatic fit above this relative residual is "not fitted"
constexpr double kMaxOutOfFrame = 0.1;  // or with more of its samples outside the frame (FirstFitOptions)
constexpr int kFitRounds = 3;           // refits with the free points re-anchored on the model
constexpr double kMaxAngle = 180.0;     // |rx|, |ry|, |rz| in degrees a parameter edit may set
constexpr double kMaxAlpha = 10.0;      // |alpha| of an animation unit (the tracker's au_limit range)

double number(const json& j, const char* key, const std::string& where) {
    if (!j.is_object() || !j.contains(key) || !j[key].is_number())
        throw StudioError(400, where + "." + key + " must be a number");
    const double v = j[key].get<double>();
    if (!std::isfinite(v)) throw StudioError(400, where + "." + key + " is not finite");
    return v;
}

double round2(double v) {
    return std::round(v * 100.0) / 100.0;
}

ft::FaceParams convert_alpha(const ft::CandideModel& model, const ft::FaceParams& p,
                             const ft::AuSelection& from, const ft::AuSelection& to) {
    ft::FaceParams out;
    out.pose = p.pose;
    out.alpha = ft::select_alpha(to, ft::expand_alpha(model, from, p.alpha));
    return out;
}

}  // namespace

// Nearest CANDIDE-3 vertex per FGNet-68 index: for each index, the vertex with the smallest mean distance to
// the ground-truth point over `facecap adapt` fits of Talking Face frames 0:500:20 (docs/studio.md). Used
// only for the indices that are not correspondences; those hold the technician's points.
const std::vector<int>& fgnet68_fill_vertices() {
    static const std::vector<int> table = {
#include "studio_fgnet68_table.inc"
    };
    return table;
}

namespace {

Sequence open_sequence(const StudioOptions& o) {
    return Sequence::open(o.sequence, o.frames.empty() ? FrameSelection{} : parse_frames(o.frames),
                          o.list.empty() ? std::nullopt : std::optional<fs::path>(o.list));
}

// FITDIR/studio.csv of an earlier session: stem -> accepted | rejected.
std::map<std::string, std::string> read_statuses(const fs::path& file) {
    std::ifstream st(file);
    std::map<std::string, std::string> status;
    std::string line;
    while (std::getline(st, line)) {
        const auto comma = line.find(',');
        if (comma == std::string::npos) continue;
        const std::string s = line.substr(comma + 1);
        if (s == "accepted" || s == "rejected") status[line.substr(0, comma)] = s;
    }
    return status;
}

// The stems of a list file (FITDIR/accepted.txt), none when it does not exist.
std::vector<std::string> read_lines(const fs::path& file) {
    std::vector<std::string> stems;
    if (fs::exists(file))
        for (const auto& [stem, line] : read_stem_list(file)) stems.push_back(stem);
    return stems;
}

}  // namespace

Studio::Studio(const StudioOptions& options, std::optional<Take> take)
    : opt_(options), take_(std::move(take)), seq_(take_ ? take_->sequence : open_sequence(options)) {
    if (take_) {
        bundle_ = take_->bundle;
        opt_.model = take_->model;
        opt_.sequence = seq_.path().string();
        for (const auto& f : take_->frames) items_.push_back(f.item);
    } else {
        items_ = seq_.items();
        if (!opt_.model.empty())
            bundle_ = std::make_shared<const ft::ModelBundle>(ft::load_bundle(opt_.model));
    }
    model_ = bundle_ ? bundle_->model : ft::CandideModel::load(opt_.wfm);
    fs::create_directories(opt_.out);
    const fs::path pfile = fs::path(opt_.out) / "persons.yaml";
    if (fs::exists(pfile)) {
        persons_ = read_person_file(pfile);
        aus_ = ft::AuSelection::parse(model_, persons_.aus);
        default_shape_ = persons_.persons.begin()->second;
    } else {
        aus_ = bundle_ ? bundle_->selection : ft::AuSelection::thesis_six(model_);
        if (bundle_) {
            default_shape_ = bundle_->shape;
        } else {
            default_shape_.sigma.assign(model_.shape_units.size(), 0.0);
            default_shape_.asym.assign(ft::asymmetric_term_names().size(), 0.0);
        }
        persons_.aus = aus_.to_string(model_);
        persons_.persons["all"] = default_shape_;
    }
    for (const auto& c : ft::correspondences(ft::Markup::Fgnet68))
        points_.push_back({c.name, c.landmark, c.vertices, c.scored});
    frames_.resize(items_.size());
    // Statuses of an earlier session; a take frame's only when its image was saved with it (it was added).
    const auto status = read_statuses(fs::path(opt_.out) / "studio.csv");
    for (std::size_t i = 0; i < frames_.size(); ++i) {
        auto it = status.find(items_[i].stem);
        if (it != status.end() && (!take_ || fs::exists(take_image(items_[i].stem))))
            frames_[i].status = it->second;
    }
}

fs::path Studio::take_image(const std::string& stem) const {
    return fs::path(opt_.out) / "take" / (stem + ".pgm");
}

Studio::~Studio() {
    if (train_thread_.joinable()) train_thread_.join();
}

const ft::PersonShape& Studio::shape_of(const std::string& stem) const {
    auto it = persons_.persons.find(person_of(stem));
    if (it == persons_.persons.end()) it = persons_.persons.find("all");
    return it == persons_.persons.end() ? default_shape_ : it->second;
}

Studio::Frame& Studio::checked(int index) {
    if (index < 0 || index >= static_cast<int>(frames_.size()))
        throw StudioError(404, "no frame " + std::to_string(index) + " (the sequence has " +
                                   std::to_string(frames_.size()) + " frames)");
    prepare(index);
    return frames_[static_cast<std::size_t>(index)];
}

Eigen::Matrix2Xd Studio::vertices(const Frame& f, const std::string& stem) const {
    ft::ImageFit fit;
    fit.pose = f.params.pose;
    fit.alpha = f.params.alpha;
    return ft::fitted_vertices(model_, shape_of(stem), aus_, fit);
}

std::vector<Eigen::Vector2d> Studio::model_points(const Eigen::Matrix2Xd& v) const {
    std::vector<Eigen::Vector2d> out;
    for (const auto& p : points_) {
        Eigen::Vector2d s = Eigen::Vector2d::Zero();
        for (int k : p.vertices) s += v.col(k);
        out.push_back(s / static_cast<double>(p.vertices.size()));
    }
    return out;
}

double Studio::energy(const Frame& f, const std::vector<Eigen::Vector2d>& mp) const {
    double e = 0;
    for (std::size_t i = 0; i < points_.size(); ++i) e += (mp[i] - f.targets[i]).squaredNorm();
    return e;
}

ft::Landmarks Studio::landmarks(const Frame& f, const Eigen::Matrix2Xd& v) const {
    ft::Landmarks lm;
    lm.markup = ft::Markup::Fgnet68;
    const auto& fill = fgnet68_fill_vertices();
    for (int i = 0; i < 68; ++i) lm.points.push_back(v.col(fill[static_cast<std::size_t>(i)]));
    for (std::size_t i = 0; i < points_.size(); ++i)
        lm.points[static_cast<std::size_t>(points_[i].landmark)] = f.targets[i];
    return lm;
}

void Studio::initial_fit(Frame& f) {
    const int w = f.image.cols, h = f.image.rows;
    auto centred = [&] {
        f.params.pose = ft::Pose{};
        f.params.pose.scale = 0.22 * h;
        f.params.pose.tx = 0.5 * (w - 1);
        f.params.pose.ty = 0.45 * (h - 1);
        f.params.alpha.assign(static_cast<std::size_t>(aus_.size()), 0.0);
        f.source = "mean";
    };
    if (!bundle_) {
        centred();
        f.message =
            "no --model given: the mean model is placed at the frame centre; drag the points onto the face";
        return;
    }
    try {
        // The enrolment's automatic first fit (tracker/enrol.hpp): Tracker::acquire plus a wider multi-start
        // search, refined; "not fitted" above a relative residual of 60 or 10 % of the face outside the
        // frame.
        ft::FirstFitOptions fo;
        fo.max_relative = kMaxRelative;
        fo.max_out_of_frame = kMaxOutOfFrame;
        const ft::FrameFit r = ft::first_fit(*bundle_, f.image, fo);
        if (r.fitted) {
            f.params = convert_alpha(model_, r.params, bundle_->selection, aus_);
            f.source = "first_fit";
            char buf[128];
            std::snprintf(buf, sizeof buf,
                          "automatic first fit, quality %.1f (relative residual, 1 = as in training)",
                          r.relative);
            f.message = buf;
            return;
        }
        centred();
        f.message = "the automatic first fit failed (" + r.reason +
                    "): the mean model is placed at the frame centre; drag the points onto the face";
    } catch (const std::exception& e) {
        centred();
        f.message = std::string("the automatic first fit failed (") + e.what() +
                    "): the mean model is placed at the centre";
    }
}

bool Studio::tracked_fit(Frame& f, int index) const {
    if (!take_) return false;
    const TakeFrame& t = take_->frames[static_cast<std::size_t>(index)];
    if (!t.params) return false;
    f.params = convert_alpha(model_, *t.params, bundle_->selection, aus_);
    f.source = "track";
    char buf[160];
    std::snprintf(buf, sizeof buf,
                  "as tracked: %s, view %d, quality %.2f (relative residual, 1 = as in training)",
                  t.state.c_str(), t.view, t.relative);
    f.message = buf;
    return true;
}

void Studio::prepare(int index) {
    Frame& f = frames_[static_cast<std::size_t>(index)];
    if (f.prepared) return;
    f.prepared = true;
    const SequenceItem& item = items_[static_cast<std::size_t>(index)];
    try {
        f.image = seq_.load_image(item);
    } catch (const std::exception& e) {
        f.error = e.what();
        return;
    }
    const fs::path gsa = fs::path(opt_.out) / (item.stem + ".gsa");
    bool have = false;
    // A take frame starts from its tracked parameters unless it was added to the training set before.
    if (fs::exists(gsa) && (!take_ || fs::exists(take_image(item.stem)))) {
        try {
            f.params = ft::face_params_from_gsa(model_, aus_, ft::read_gsa(gsa), gsa.string());
            f.source = "gsa";
            f.message = "fit read from " + gsa.string();
            have = true;
        } catch (const std::exception& e) {
            f.message = std::string(e.what()) + " (ignored)";
        }
    }
    if (!have && !tracked_fit(f, index)) {
        const std::string earlier = f.message;
        initial_fit(f);
        if (!earlier.empty()) f.message = earlier + "; " + f.message;
    }
    f.initial = f.params;
    const auto mp = model_points(vertices(f, item.stem));
    f.targets = mp;
    f.pinned.assign(points_.size(), false);
    const fs::path pts = fs::path(opt_.out) / (item.stem + ".pts");
    if (have && fs::exists(pts)) {
        try {
            const ft::Landmarks lm = ft::read_pts(pts);
            ft::check_landmarks(lm, pts.string(), f.image.cols, f.image.rows);
            for (std::size_t i = 0; i < points_.size(); ++i) {
                f.targets[i] = lm.points.at(static_cast<std::size_t>(points_[i].landmark));
                f.pinned[i] = true;
            }
        } catch (const std::exception& e) {
            f.targets = mp;
            f.pinned.assign(points_.size(), false);
            f.message += std::string("; ") + e.what() + " (points ignored)";
        }
    }
}

json Studio::frame_json(int index) const {
    const Frame& f = frames_[static_cast<std::size_t>(index)];
    const SequenceItem& item = items_[static_cast<std::size_t>(index)];
    json j = {{"index", index}, {"stem", item.stem}, {"status", f.status}};
    if (take_) {
        j["track"] = take_frame_json(static_cast<std::size_t>(index));
        j["added"] = j["track"]["added"];
    }
    if (!f.error.empty()) {
        j["error"] = f.error;
        return j;
    }
    j["width"] = f.image.cols;
    j["height"] = f.image.rows;
    j["source"] = f.source;
    j["message"] = f.message;
    const auto& p = f.params.pose;
    j["params"] = {{"rx", p.rx},
                   {"ry", p.ry},
                   {"rz", p.rz},
                   {"scale", p.scale},
                   {"tx", p.tx},
                   {"ty", p.ty},
                   {"alpha", f.params.alpha}};
    const Eigen::Matrix2Xd v = vertices(f, item.stem);
    json vs = json::array();
    for (int i = 0; i < v.cols(); ++i) vs.push_back({round2(v(0, i)), round2(v(1, i))});
    j["vertices"] = vs;
    const auto mp = model_points(v);
    json ts = json::array(), ms = json::array();
    for (std::size_t i = 0; i < points_.size(); ++i) {
        ts.push_back(
            {{"x", f.targets[i].x()}, {"y", f.targets[i].y()}, {"pinned", static_cast<bool>(f.pinned[i])}});
        ms.push_back({mp[i].x(), mp[i].y()});
    }
    j["targets"] = ts;
    j["model_points"] = ms;
    j["energy"] = energy(f, mp);
    j["saved"] = fs::exists(fs::path(opt_.out) / (item.stem + ".gsa"));
    return j;
}

json Studio::take_frame_json(std::size_t i) const {
    const TakeFrame& t = take_->frames[i];
    return {{"index", i},
            {"stem", items_[i].stem},
            {"seq", t.seq},
            {"state", t.state},
            {"view", t.view},
            {"residual", t.residual},
            {"relative", t.relative},
            {"status", frames_[i].status},
            {"added", frames_[i].status == "accepted" && fs::exists(take_image(items_[i].stem))}};
}

json Studio::take_json() const {
    json frames = json::array();
    std::vector<std::size_t> order;
    for (std::size_t i = 0; i < take_->frames.size(); ++i) {
        frames.push_back(take_frame_json(i));
        if (std::isfinite(take_->frames[i].relative)) order.push_back(i);
    }
    // The worst first: the highest relative residual (frames without a fit are not ranked).
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
        return take_->frames[a].relative > take_->frames[b].relative;
    });
    return {{"kind", take_->kind},   {"path", take_->path.string()},
            {"model", take_->model}, {"training", opt_.training},
            {"note", take_->note},   {"frames", frames},
            {"worst", order}};
}

json Studio::take() {
    std::lock_guard lock(mutex_);
    if (!take_)
        throw StudioError(400, "GET /api/take: no take is open (facecap studio --track or --session)");
    return take_json();
}

json Studio::session() {
    std::lock_guard lock(mutex_);
    json frames = json::array();
    for (std::size_t i = 0; i < frames_.size(); ++i)
        frames.push_back({{"index", i}, {"stem", items_[i].stem}, {"status", frames_[i].status}});
    json faces = json::array();
    for (const auto& t : model_.faces) faces.push_back({t[0], t[1], t[2]});
    json aus = json::array();
    for (int k : aus_.indices())
        aus.push_back({{"index", k},
                       {"key", model_.animation_units[static_cast<std::size_t>(k)].key},
                       {"name", model_.animation_units[static_cast<std::size_t>(k)].name}});
    json pts = json::array();
    for (const auto& p : points_)
        pts.push_back({{"name", p.name}, {"landmark", p.landmark}, {"scored", p.scored}});
    json j = {{"mode", take_ ? "take" : "training"},
              {"sequence", opt_.sequence},
              {"out", opt_.out},
              {"model", opt_.model},
              {"frames", frames},
              {"faces", faces},
              {"aus", aus},
              {"points", pts}};
    if (take_) j["take"] = take_json();
    return j;
}

json Studio::frame(int index) {
    std::lock_guard lock(mutex_);
    checked(index);
    return frame_json(index);
}

std::vector<std::uint8_t> Studio::frame_jpeg(int index) {
    std::lock_guard lock(mutex_);
    const Frame& f = checked(index);
    if (!f.error.empty()) throw StudioError(422, f.error);
    return hal::encode_jpeg(f.image, 92);
}

json Studio::fit(int index, const json& body) {
    std::lock_guard lock(mutex_);
    Frame& f = checked(index);
    if (!f.error.empty()) throw StudioError(422, f.error);
    if (!body.is_object() || !body.contains("targets") || !body["targets"].is_array() ||
        body["targets"].size() != points_.size())
        throw StudioError(400, "the body needs 'targets': an array of " + std::to_string(points_.size()) +
                                   " {x, y, pinned}");
    std::vector<Eigen::Vector2d> targets;
    std::vector<bool> pinned;
    const double lim = 4.0 * std::max(f.image.cols, f.image.rows);
    for (std::size_t i = 0; i < points_.size(); ++i) {
        const json& t = body["targets"][i];
        const std::string where = "targets[" + std::to_string(i) + "]";
        const double x = number(t, "x", where), y = number(t, "y", where);
        if (std::abs(x) > lim || std::abs(y) > lim)
            throw StudioError(400, where + " lies far outside the frame");
        targets.emplace_back(x, y);
        pinned.push_back(t.contains("pinned") && t["pinned"].is_boolean() && t["pinned"].get<bool>());
    }
    const std::string& stem = items_[static_cast<std::size_t>(index)].stem;
    Frame trial = f;
    trial.targets = targets;
    trial.pinned = pinned;
    if (std::find(pinned.begin(), pinned.end(), true) != pinned.end()) {
        ft::AdaptOptions opt;
        opt.aus = aus_;
        opt.robust = false;  // every pinned point counts: the technician placed it
        for (int round = 0; round < kFitRounds; ++round) {
            const Eigen::Matrix2Xd v = vertices(trial, stem);
            const auto mp = model_points(v);
            for (std::size_t i = 0; i < points_.size(); ++i)
                if (!pinned[i]) trial.targets[i] = mp[i];  // free points hold the current fit in place
            const ft::ImageFit r =
                ft::fit_image(model_, shape_of(stem), landmarks(trial, v), opt, trial.params.pose);
            for (double a : r.alpha)
                if (!std::isfinite(a))
                    throw StudioError(422, stem + ": the fit to these points did not converge");
            if (!std::isfinite(r.pose.scale) || !std::isfinite(r.pose.tx) || !std::isfinite(r.pose.ty) ||
                r.pose.scale <= 1e-2)
                throw StudioError(422,
                                  stem + ": the points cannot be fitted (degenerate pose); move them apart");
            trial.params = {r.pose, r.alpha};
        }
    }
    const auto mp = model_points(vertices(trial, stem));
    for (std::size_t i = 0; i < points_.size(); ++i)
        if (!pinned[i]) trial.targets[i] = mp[i];
    f = std::move(trial);
    return frame_json(index);
}

json Studio::set_params(int index, const json& body) {
    std::lock_guard lock(mutex_);
    Frame& f = checked(index);
    if (!f.error.empty()) throw StudioError(422, f.error);
    if (!body.is_object() || !body.contains("params") || !body["params"].is_object())
        throw StudioError(400, "the body needs 'params': {rx, ry, rz, scale, tx, ty, alpha}");
    const json& p = body["params"];
    ft::FaceParams fp;
    fp.pose.rx = number(p, "rx", "params");
    fp.pose.ry = number(p, "ry", "params");
    fp.pose.rz = number(p, "rz", "params");
    fp.pose.scale = number(p, "scale", "params");
    fp.pose.tx = number(p, "tx", "params");
    fp.pose.ty = number(p, "ty", "params");
    // Range-checked before anything is stored (issue 22): what is kept can always be saved as a GSA.
    const double lim = 4.0 * std::max(f.image.cols, f.image.rows);
    auto in_range = [](double v, double lo, double hi, const char* key, const char* unit) {
        if (!(v >= lo && v <= hi)) {
            char buf[160];
            std::snprintf(buf, sizeof buf, "params.%s = %.6g is outside %g..%g%s", key, v, lo, hi, unit);
            throw StudioError(400, buf);
        }
    };
    in_range(fp.pose.rx, -kMaxAngle, kMaxAngle, "rx", " degrees");
    in_range(fp.pose.ry, -kMaxAngle, kMaxAngle, "ry", " degrees");
    in_range(fp.pose.rz, -kMaxAngle, kMaxAngle, "rz", " degrees");
    if (!(fp.pose.scale > 0)) throw StudioError(400, "params.scale must be positive");
    in_range(fp.pose.scale, 0, lim, "scale", " pixels per model unit (4 x the frame size)");
    in_range(fp.pose.tx, -lim, lim, "tx", " pixels (4 x the frame size)");
    in_range(fp.pose.ty, -lim, lim, "ty", " pixels (4 x the frame size)");
    if (!p.contains("alpha") || !p["alpha"].is_array() ||
        p["alpha"].size() != static_cast<std::size_t>(aus_.size()))
        throw StudioError(400,
                          "params.alpha must be an array of " + std::to_string(aus_.size()) + " numbers");
    for (const auto& a : p["alpha"]) {
        if (!a.is_number() || !std::isfinite(a.get<double>()))
            throw StudioError(400, "params.alpha holds a non-number");
        in_range(a.get<double>(), -kMaxAlpha, kMaxAlpha, "alpha[]", " (animation unit)");
        fp.alpha.push_back(a.get<double>());
    }
    f.params = fp;
    const auto mp = model_points(vertices(f, items_[static_cast<std::size_t>(index)].stem));
    for (std::size_t i = 0; i < points_.size(); ++i)
        if (!f.pinned[i]) f.targets[i] = mp[i];
    return frame_json(index);
}

json Studio::set_status(int index, const json& body) {
    std::lock_guard lock(mutex_);
    Frame& f = checked(index);
    if (!body.is_object() || !body.contains("status") || !body["status"].is_string())
        throw StudioError(400, "the body needs 'status': \"accepted\", \"rejected\" or \"none\"");
    const std::string s = body["status"].get<std::string>();
    if (s != "accepted" && s != "rejected" && s != "none")
        throw StudioError(400, "status must be \"accepted\", \"rejected\" or \"none\", not \"" + s + "\"");
    if (s == "accepted" && !f.error.empty())
        throw StudioError(422, "a frame that cannot be read cannot be accepted: " + f.error);
    f.status = s;
    return frame_json(index);
}

json Studio::reset(int index) {
    std::lock_guard lock(mutex_);
    Frame& f = checked(index);
    if (!f.error.empty()) throw StudioError(422, f.error);
    f.params = f.initial;
    f.targets = model_points(vertices(f, items_[static_cast<std::size_t>(index)].stem));
    f.pinned.assign(points_.size(), false);
    return frame_json(index);
}

json Studio::save() {
    std::lock_guard lock(mutex_);
    return save_locked();
}

// One accepted frame: FITDIR/<stem>.gsa and .pts and, for a take frame, its image FITDIR/take/<stem>.pgm (the
// luma the tracker saw, lossless) and its person in persons.yaml (the shape it is shown with).
void Studio::save_frame(const fs::path& out, std::size_t i, std::vector<std::string>& stems,
                        std::vector<Eigen::Matrix2Xd>& verts) {
    const Frame& f = frames_[i];
    const std::string& stem = items_[i].stem;
    const ft::PersonShape shape = shape_of(stem);
    const fs::path gsa_path = out / (stem + ".gsa");
    ft::write_gsa(gsa_path, ft::to_gsa(model_, f.params.pose, shape.sigma,
                                       ft::expand_alpha(model_, aus_, f.params.alpha)));
    // What the files hold is what a reader gets back: vertices from the GSA as written (float32).
    const ft::FaceParams read_back =
        ft::face_params_from_gsa(model_, aus_, ft::read_gsa(gsa_path), gsa_path.string());
    ft::ImageFit fit;
    fit.pose = read_back.pose;
    fit.alpha = read_back.alpha;
    const Eigen::Matrix2Xd v = ft::fitted_vertices(model_, shape, aus_, fit);
    ft::write_pts(out / (stem + ".pts"), landmarks(f, v));
    if (take_) {
        fs::create_directories(out / "take");
        if (!fs::exists(take_image(stem))) hal::write_pgm(take_image(stem), f.image);
        if (!persons_.persons.count(person_of(stem)) && !persons_.persons.count("all"))
            persons_.persons[person_of(stem)] = shape;
    }
    stems.push_back(stem);
    verts.push_back(v);
}

std::set<std::string> Studio::take_stems_managed() const {
    std::set<std::string> mine;
    for (std::size_t i = 0; i < items_.size(); ++i)
        if (frames_[i].status != "none" || fs::exists(take_image(items_[i].stem)))
            mine.insert(items_[i].stem);
    return mine;
}

std::vector<std::string> Studio::kept_training_stems() const {
    const std::set<std::string> mine = take_stems_managed();
    // The fit folder's training set: accepted.txt, else (a folder `facecap adapt` wrote) every fit in it.
    const fs::path list = fs::path(opt_.out) / "accepted.txt";
    std::vector<std::string> stems = read_lines(list);
    if (!fs::exists(list)) {
        for (const auto& e : fs::directory_iterator(opt_.out))
            if (e.is_regular_file() && e.path().extension() == ".gsa")
                stems.push_back(e.path().stem().string());
        std::sort(stems.begin(), stems.end());
    }
    std::vector<std::string> kept;
    for (const auto& stem : stems)
        if (!mine.count(stem)) kept.push_back(stem);
    return kept;
}

// persons.yaml, accepted.txt, studio.csv and vertices.csv of the saved frames; reviewing a take, the fit
// folder's other training frames stay in them (their vertices from their GSA files).
void Studio::save_lists(const fs::path& out, const std::vector<std::string>& stems,
                        const std::vector<Eigen::Matrix2Xd>& verts) {
    std::vector<std::string> all;
    std::vector<std::optional<Eigen::Matrix2Xd>> all_verts;
    std::vector<std::string> other_status;
    if (take_) {
        for (const auto& stem : kept_training_stems()) {
            all.push_back(stem);
            all_verts.emplace_back();
            try {
                const fs::path g = out / (stem + ".gsa");
                const ft::FaceParams p = ft::face_params_from_gsa(model_, aus_, ft::read_gsa(g), g.string());
                ft::ImageFit fit;
                fit.pose = p.pose;
                fit.alpha = p.alpha;
                all_verts.back() = ft::fitted_vertices(model_, shape_of(stem), aus_, fit);
            } catch (const std::exception&) {
                // an unreadable fit keeps its place in the list; `facecap train` names the file
            }
        }
        const std::set<std::string> mine = take_stems_managed();
        for (const auto& [stem, st] : read_statuses(out / "studio.csv"))
            if (!mine.count(stem)) other_status.push_back(stem + "," + st);
    }
    for (std::size_t k = 0; k < stems.size(); ++k) all.push_back(stems[k]), all_verts.emplace_back(verts[k]);
    PersonFile pf = persons_;
    pf.aus = aus_.to_string(model_);
    write_person_file(out / "persons.yaml", pf);
    std::FILE* l = open_for_write(out / "accepted.txt");
    for (const auto& s : all) std::fprintf(l, "%s\n", s.c_str());
    std::fclose(l);
    std::FILE* st = open_for_write(out / "studio.csv");
    for (const auto& line : other_status) std::fprintf(st, "%s\n", line.c_str());
    for (std::size_t i = 0; i < frames_.size(); ++i)
        if (frames_[i].status != "none")
            std::fprintf(st, "%s,%s\n", items_[i].stem.c_str(), frames_[i].status.c_str());
    std::fclose(st);
    VerticesCsv csv(out / "vertices.csv", model_.vertex_count());
    for (std::size_t k = 0; k < all.size(); ++k) csv.row(all[k], all_verts[k] ? &*all_verts[k] : nullptr);
}

json Studio::save_locked() {
    const fs::path out(opt_.out);
    fs::create_directories(out);
    std::vector<std::string> stems;
    std::vector<Eigen::Matrix2Xd> verts;
    for (std::size_t i = 0; i < frames_.size(); ++i) {
        if (frames_[i].status != "accepted") continue;
        prepare(static_cast<int>(i));
        if (frames_[i].error.empty()) save_frame(out, i, stems, verts);
    }
    save_lists(out, stems, verts);
    json j = {{"saved", stems}, {"out", opt_.out}};
    if (take_) j["training"] = read_lines(out / "accepted.txt");
    return j;
}

json Studio::add(int index) {
    std::lock_guard lock(mutex_);
    if (!take_)
        throw StudioError(
            400, "POST /api/frame/N/add: only when reviewing a take (facecap studio --track or --session)");
    Frame& f = checked(index);
    if (!f.error.empty()) throw StudioError(422, "a frame that cannot be read cannot be added: " + f.error);
    f.status = "accepted";
    const json s = save_locked();
    json j = frame_json(index);
    j["training"] = s["training"];
    return j;
}

json Studio::start_train(const json& body) {
    std::lock_guard lock(mutex_);
    if (!body.is_object() || !body.contains("name") || !body["name"].is_string())
        throw StudioError(400, "the body needs 'name': the actor's model name");
    const std::string name = body["name"].get<std::string>();
    if (const Status name_ok = ft::check_model_name(name); !name_ok) throw StudioError(400, name_ok.error());
    if (job_.state == "running") throw StudioError(409, "a training is already running");
    const json s = save_locked();
    const json& trained = take_ ? s["training"] : s["saved"];
    if (trained.size() < 2)
        throw StudioError(422, std::string(take_ ? "the training set needs at least 2 frames"
                                                 : "accept at least 2 frames before training") +
                                   " (accepted: " + std::to_string(trained.size()) + ")");
    const fs::path model_path = fs::path(opt_.out) / (name + ".fcm");
    std::vector<std::string> args = train_args(name, model_path.string());
    if (train_thread_.joinable()) train_thread_.join();
    job_ = TrainJob{};
    job_.state = "running";
    job_.name = name;
    job_.model_path = model_path.string();
    job_.log_path = (fs::path(opt_.out) / "train.log").string();
    for (const auto& st : trained) job_.stems.push_back(st.get<std::string>());
    train_thread_ = std::thread(&Studio::train_worker, this, args, job_.log_path);
    return {{"state", "running"}, {"model", job_.model_path}, {"frames", job_.stems.size()}};
}

// `facecap train` on the fit folder's training set: the sequence's accepted frames or, reviewing a take, the
// training frames of --training plus the take frames added (their images in FITDIR/take; a stem in both is
// the take's, the last sequence given).
std::vector<std::string> Studio::train_args(const std::string& name, const std::string& model_path) const {
    const fs::path out(opt_.out);
    std::vector<std::string> args = {opt_.self_exe, "train"};
    if (!take_) {
        args.insert(args.end(), {"--sequence", opt_.sequence});
    } else {
        const auto kept = kept_training_stems();
        if (!kept.empty() && opt_.training.empty())
            throw StudioError(422, (out / "accepted.txt").string() + " lists " + std::to_string(kept.size()) +
                                       " training frames that are not in this take (e.g. " + kept.front() +
                                       "): give their sequence with --training");
        if (!kept.empty()) args.insert(args.end(), {"--sequence", opt_.training});
        args.insert(args.end(), {"--sequence", (out / "take").string()});
    }
    args.insert(args.end(), {"--fits", opt_.out, "--list", (out / "accepted.txt").string(), "--out",
                             model_path, "--name", name, "--wfm", opt_.wfm});
    return args;
}

void Studio::train_worker(std::vector<std::string> args, std::string log_path) {
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&fa, 1, 2);
    pid_t pid = -1;
    const int rc = posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&fa);
    int status = 0;
    if (rc == 0) waitpid(pid, &status, 0);
    std::string log;
    {
        std::ifstream lf(log_path);
        std::ostringstream ss;
        ss << lf.rdbuf();
        log = ss.str();
    }
    json residuals = json::array(), views = json::array();
    std::string state = "done", message;
    if (rc != 0) {
        state = "failed";
        message = "cannot start " + args[0] + ": " + std::strerror(rc);
    } else if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
        state = "failed";
        const auto last = log.find_last_of('\n', log.size() >= 2 ? log.size() - 2 : 0);
        message = "facecap train failed: " + (last == std::string::npos ? log : log.substr(last + 1));
    } else {
        try {
            std::vector<std::pair<std::string, ft::FaceParams>> items;
            std::vector<cv::Mat> images;
            {
                std::lock_guard lock(mutex_);
                // This studio's frames of the training set (reviewing a take: the frames added from it).
                for (std::size_t i = 0; i < frames_.size(); ++i)
                    if (frames_[i].status == "accepted" && frames_[i].prepared && frames_[i].error.empty() &&
                        std::find(job_.stems.begin(), job_.stems.end(), items_[i].stem) != job_.stems.end()) {
                        items.emplace_back(items_[i].stem, frames_[i].params);
                        images.push_back(frames_[i].image);
                    }
            }
            const ft::ModelBundle b = ft::load_bundle(job_.model_path);
            for (const auto& v : b.views) views.push_back({{"yaw", v.spec.yaw}, {"images", v.images}});
            const ft::ShapedModel shaped(b.model, b.base(), b.selection);
            for (std::size_t k = 0; k < items.size(); ++k) {
                const ft::FaceParams p = convert_alpha(b.model, items[k].second, aus_, b.selection);
                // The view whose yaw range holds the frame's yaw (else the nearest view).
                std::size_t best = 0;
                double dist = 1e300;
                for (std::size_t v = 0; v < b.views.size(); ++v) {
                    const auto& sp = b.views[v].spec;
                    const double d = p.pose.ry < sp.yaw_min
                                         ? sp.yaw_min - p.pose.ry
                                         : (p.pose.ry > sp.yaw_max ? p.pose.ry - sp.yaw_max : 0.0);
                    if (d < dist) dist = d, best = v;
                }
                const double e = ft::residual_energy(b.views[best], images[k], shaped, p);
                residuals.push_back(
                    {{"stem", items[k].first},
                     {"view", b.views[best].spec.yaw},
                     {"residual", e},
                     {"relative",
                      b.views[best].train_residual > 0 ? e / b.views[best].train_residual : 0.0}});
            }
        } catch (const std::exception& e) {
            state = "failed";
            message = std::string("reading the trained model: ") + e.what();
        }
    }
    std::lock_guard lock(mutex_);
    job_.state = state;
    job_.message = message;
    job_.residuals = residuals;
    job_.views = views;
    job_.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

json Studio::train_status() {
    std::lock_guard lock(mutex_);
    std::string tail;
    {
        std::ifstream lf(job_.log_path);
        std::string line;
        std::vector<std::string> lines;
        while (std::getline(lf, line)) lines.push_back(line);
        for (std::size_t i = lines.size() > 8 ? lines.size() - 8 : 0; i < lines.size(); ++i)
            tail += lines[i] + "\n";
    }
    return {{"state", job_.state},     {"name", job_.name},           {"model", job_.model_path},
            {"message", job_.message}, {"residuals", job_.residuals}, {"views", job_.views},
            {"frames", job_.stems},    {"seconds", job_.seconds},     {"log", tail}};
}

}  // namespace facecap::tools::studio
