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

Studio::Studio(const StudioOptions& options)
    : opt_(options),
      seq_(Sequence::open(options.sequence,
                          options.frames.empty() ? FrameSelection{} : parse_frames(options.frames),
                          options.list.empty() ? std::nullopt : std::optional<fs::path>(options.list))) {
    if (!opt_.model.empty()) {
        bundle_ = std::make_unique<ft::ModelBundle>(ft::load_bundle(opt_.model));
        model_ = bundle_->model;
    } else {
        model_ = ft::CandideModel::load(opt_.wfm);
    }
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
    frames_.resize(seq_.items().size());
    // Statuses of an earlier session.
    std::ifstream st(fs::path(opt_.out) / "studio.csv");
    std::map<std::string, std::string> status;
    std::string line;
    while (std::getline(st, line)) {
        const auto comma = line.find(',');
        if (comma == std::string::npos) continue;
        status[line.substr(0, comma)] = line.substr(comma + 1);
    }
    for (std::size_t i = 0; i < frames_.size(); ++i) {
        auto it = status.find(seq_.items()[i].stem);
        if (it != status.end() && (it->second == "accepted" || it->second == "rejected"))
            frames_[i].status = it->second;
    }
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

void Studio::prepare(int index) {
    Frame& f = frames_[static_cast<std::size_t>(index)];
    if (f.prepared) return;
    f.prepared = true;
    const SequenceItem& item = seq_.items()[static_cast<std::size_t>(index)];
    try {
        f.image = seq_.load_image(item);
    } catch (const std::exception& e) {
        f.error = e.what();
        return;
    }
    const fs::path gsa = fs::path(opt_.out) / (item.stem + ".gsa");
    bool have = false;
    if (fs::exists(gsa)) {
        try {
            f.params = ft::face_params_from_gsa(model_, aus_, ft::read_gsa(gsa), gsa.string());
            f.source = "gsa";
            f.message = "fit read from " + gsa.string();
            have = true;
        } catch (const std::exception& e) {
            f.message = std::string(e.what()) + " (ignored)";
        }
    }
    if (!have) {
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
    const SequenceItem& item = seq_.items()[static_cast<std::size_t>(index)];
    json j = {{"index", index}, {"stem", item.stem}, {"status", f.status}};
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

json Studio::session() {
    std::lock_guard lock(mutex_);
    json frames = json::array();
    for (std::size_t i = 0; i < frames_.size(); ++i)
        frames.push_back({{"index", i}, {"stem", seq_.items()[i].stem}, {"status", frames_[i].status}});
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
    return {{"sequence", opt_.sequence},
            {"out", opt_.out},
            {"model", opt_.model},
            {"frames", frames},
            {"faces", faces},
            {"aus", aus},
            {"points", pts}};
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
    const std::string& stem = seq_.items()[static_cast<std::size_t>(index)].stem;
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
    const auto mp = model_points(vertices(f, seq_.items()[static_cast<std::size_t>(index)].stem));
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
    f.targets = model_points(vertices(f, seq_.items()[static_cast<std::size_t>(index)].stem));
    f.pinned.assign(points_.size(), false);
    return frame_json(index);
}

json Studio::save() {
    std::lock_guard lock(mutex_);
    return save_locked();
}

json Studio::save_locked() {
    const fs::path out(opt_.out);
    fs::create_directories(out);
    json saved = json::array();
    std::vector<std::string> accepted;
    std::vector<Eigen::Matrix2Xd> verts;
    for (std::size_t i = 0; i < frames_.size(); ++i) {
        Frame& f = frames_[i];
        if (f.status != "accepted") continue;
        prepare(static_cast<int>(i));
        if (!f.error.empty()) continue;
        const std::string& stem = seq_.items()[i].stem;
        const ft::PersonShape& shape = shape_of(stem);
        const fs::path gsa_path = out / (stem + ".gsa");
        ft::write_gsa(gsa_path, ft::to_gsa(model_, f.params.pose, shape.sigma,
                                           ft::expand_alpha(model_, aus_, f.params.alpha)));
        // What the files hold is what a reader gets back: vertices from the GSA as written (float32).
        const ft::FaceParams read_back = ft::face_params_from_gsa(model_, aus_, ft::read_gsa(gsa_path), gsa_path.string());
        ft::ImageFit fit;
        fit.pose = read_back.pose;
        fit.alpha = read_back.alpha;
        const Eigen::Matrix2Xd v = ft::fitted_vertices(model_, shape, aus_, fit);
        ft::write_pts(out / (stem + ".pts"), landmarks(f, v));
        accepted.push_back(stem);
        verts.push_back(v);
        saved.push_back(stem);
    }
    PersonFile pf = persons_;
    pf.aus = aus_.to_string(model_);
    write_person_file(out / "persons.yaml", pf);
    {
        std::FILE* l = open_for_write(out / "accepted.txt");
        for (const auto& s : accepted) std::fprintf(l, "%s\n", s.c_str());
        std::fclose(l);
        std::FILE* st = open_for_write(out / "studio.csv");
        for (std::size_t i = 0; i < frames_.size(); ++i)
            if (frames_[i].status != "none")
                std::fprintf(st, "%s,%s\n", seq_.items()[i].stem.c_str(), frames_[i].status.c_str());
        std::fclose(st);
        VerticesCsv csv(out / "vertices.csv", model_.vertex_count());
        for (std::size_t k = 0; k < accepted.size(); ++k) csv.row(accepted[k], &verts[k]);
    }
    return {{"saved", saved}, {"out", opt_.out}};
}

json Studio::start_train(const json& body) {
    std::lock_guard lock(mutex_);
    if (!body.is_object() || !body.contains("name") || !body["name"].is_string())
        throw StudioError(400, "the body needs 'name': the actor's model name");
    const std::string name = body["name"].get<std::string>();
    if (const Status name_ok = ft::check_model_name(name); !name_ok) throw StudioError(400, name_ok.error());
    if (job_.state == "running") throw StudioError(409, "a training is already running");
    const json s = save_locked();
    if (s["saved"].size() < 2)
        throw StudioError(422, "accept at least 2 frames before training (accepted: " +
                                   std::to_string(s["saved"].size()) + ")");
    if (train_thread_.joinable()) train_thread_.join();
    job_ = TrainJob{};
    job_.state = "running";
    job_.name = name;
    job_.model_path = (fs::path(opt_.out) / (name + ".fcm")).string();
    job_.log_path = (fs::path(opt_.out) / "train.log").string();
    for (const auto& st : s["saved"]) job_.stems.push_back(st.get<std::string>());
    std::vector<std::string> args = {
        opt_.self_exe, "train",         "--sequence", opt_.sequence,
        "--fits",      opt_.out,        "--list",     (fs::path(opt_.out) / "accepted.txt").string(),
        "--out",       job_.model_path, "--name",     name,
        "--wfm",       opt_.wfm};
    train_thread_ = std::thread(&Studio::train_worker, this, args, job_.log_path);
    return {{"state", "running"}, {"model", job_.model_path}, {"frames", job_.stems.size()}};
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
    json residuals = json::array();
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
                for (std::size_t i = 0; i < frames_.size(); ++i)
                    if (std::find(job_.stems.begin(), job_.stems.end(), seq_.items()[i].stem) !=
                        job_.stems.end()) {
                        items.emplace_back(seq_.items()[i].stem, frames_[i].params);
                        images.push_back(frames_[i].image);
                    }
            }
            const ft::ModelBundle b = ft::load_bundle(job_.model_path);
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
    return {{"state", job_.state},
            {"name", job_.name},
            {"model", job_.model_path},
            {"message", job_.message},
            {"residuals", job_.residuals},
            {"seconds", job_.seconds},
            {"log", tail}};
}

}  // namespace facecap::tools::studio
