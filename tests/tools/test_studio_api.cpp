// The studio's HTTP layer (Api::handle, no sockets) against hostile requests (issue 22 defects 1, 2, 10):
// invalid UTF-8 in a path, foreign Host or Origin, a missing token, a text/plain POST, absurd parameters; and
// reviewing a tracked take (issue 21 item 8): its timeline, frames, correcting, adding and retraining.
#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <fstream>
#include <map>
#include <thread>

#include "../hal/hal_test_util.hpp"
#include "facecap/hal/image_io.hpp"
#include "facecap/session/rows_file.hpp"
#include "facecap/tracker/error_measure.hpp"
#include "facecap/tracker/landmarks.hpp"
#include "facecap/tracker/training.hpp"
#include "studio_http.hpp"
#include "studio_take.hpp"
#include "test_data.hpp"
#include "track_plot.hpp"

namespace fs = std::filesystem;
using namespace facecap::tools::studio;

namespace {

constexpr int kPort = 8765;

class StudioApi : public ::testing::Test {
  protected:
    void SetUp() override {
        FACECAP_REQUIRE_DATA("talking_face/images/franck_00002.jpg");
        dir_ = facecap::test::fresh_temp_dir();
        const fs::path tf = facecap::test::data_dir() / "talking_face";
        fs::create_directories(dir_ / "seq/images");
        fs::create_directories(dir_ / "seq/points");
        for (const char* s : {"franck_00000", "franck_00001", "franck_00002"}) {
            fs::create_symlink(tf / "images" / (std::string(s) + ".jpg"), dir_ / "seq/images" / (std::string(s) + ".jpg"));
            fs::create_symlink(tf / "points" / (std::string(s) + ".pts"), dir_ / "seq/points" / (std::string(s) + ".pts"));
        }
        StudioOptions o;
        o.sequence = (dir_ / "seq").string();
        o.out = (dir_ / "fit").string();
        o.wfm = (facecap::test::data_dir() / "candide3/candide3.wfm").string();
        o.self_exe = "/bin/false";
        studio_ = std::make_unique<Studio>(o);
        api_ = std::make_unique<Api>(*studio_, make_token(), kPort);
    }
    HttpRequest req(std::string method, std::string path, std::string body = {}) const {
        HttpRequest r;
        r.method = std::move(method);
        r.path = std::move(path);
        r.host = "127.0.0.1:" + std::to_string(kPort);
        r.token_header = api_->token();
        r.body = std::move(body);
        if (r.method == "POST") r.content_type = "application/json";
        return r;
    }
    // The reply, checked to be a JSON error when the status is not 2xx.
    HttpReply call(const HttpRequest& r) const {
        HttpReply rep = api_->handle(r);
        if (rep.status >= 300) {
            EXPECT_EQ(rep.content_type, "application/json");
            const json j = json::parse(rep.body);  // throws (fails the test) if not JSON
            EXPECT_TRUE(j.contains("error")) << rep.body;
        }
        return rep;
    }
    fs::path dir_;
    std::unique_ptr<Studio> studio_;
    std::unique_ptr<Api> api_;
};

}  // namespace

TEST_F(StudioApi, InvalidUtf8InThePathIsA404NotACrash) {
    EXPECT_EQ(call(req("GET", "/\xff")).status, 404);
    EXPECT_EQ(call(req("GET", "/api/frame/\xff\xfe/image")).status, 404);
    EXPECT_EQ(call(req("POST", "/api/\xc3")).status, 404);
    // Invalid UTF-8 in a JSON body is a 400, not an exception either.
    EXPECT_EQ(call(req("POST", "/api/frame/0/status", "{\"status\": \"\xff\"}")).status, 400);
    EXPECT_EQ(call(req("GET", "/api/session")).status, 200);
}

TEST_F(StudioApi, HostOriginTokenAndContentTypeAreChecked) {
    // The page carries the token; a foreign Host gets neither page nor token (DNS rebinding).
    HttpReply page = call(req("GET", "/"));
    ASSERT_EQ(page.status, 200);
    EXPECT_NE(page.body.find("<meta name=\"facecap-token\" content=\"" + api_->token() + "\">"), std::string::npos);
    for (const char* host : {"evil.example:8765", "127.0.0.1", "127.0.0.1:80", "localhost:87650", "", "0.0.0.0:8765"}) {
        HttpRequest r = req("GET", "/");
        r.host = host;
        const HttpReply rep = call(r);
        EXPECT_EQ(rep.status, 403) << host;
        EXPECT_EQ(rep.body.find(api_->token()), std::string::npos) << host;
    }
    HttpRequest r = req("GET", "/api/session");
    r.host = "localhost:8765";
    EXPECT_EQ(call(r).status, 200);
    // Cross-site: a foreign Origin is refused even with the token; the own origin passes.
    r = req("POST", "/api/save", "{}");
    r.origin = "http://evil.example";
    EXPECT_EQ(call(r).status, 403);
    r.origin = "http://127.0.0.1:8765";
    EXPECT_EQ(call(r).status, 200);
    // The token: required on every API call, wrong or missing refused; ?token= only for GET.
    for (const std::string& token : {std::string(), std::string("0123"), api_->token().substr(1) + "x"}) {
        r = req("GET", "/api/session");
        r.token_header = token;
        EXPECT_EQ(call(r).status, 403) << token;
    }
    r = req("GET", "/api/frame/0/image");
    r.token_header.clear();
    r.token_query = api_->token();
    EXPECT_EQ(call(r).status, 200);
    r = req("POST", "/api/frame/0/reset", "{}");
    r.token_header.clear();
    r.token_query = api_->token();
    EXPECT_EQ(call(r).status, 403);
    // The CSRF of the issue: text/plain POST /api/train. Refused (no token) and, with the token, 415.
    r = req("POST", "/api/train", R"({"name": "csrf"})");
    r.content_type = "text/plain";
    r.token_header.clear();
    EXPECT_EQ(call(r).status, 403);
    r.token_header = api_->token();
    EXPECT_EQ(call(r).status, 415);
    r.content_type = "application/x-www-form-urlencoded";
    EXPECT_EQ(call(r).status, 415);
    EXPECT_FALSE(fs::exists(dir_ / "fit/csrf.fcm"));
    EXPECT_EQ(json::parse(call(req("GET", "/api/train")).body)["state"], "idle");
}

TEST_F(StudioApi, ParametersAreRangeCheckedBeforeTheyAreStored) {
    const json before = json::parse(call(req("GET", "/api/frame/0")).body)["params"];
    auto with = [&](const char* key, double v) {
        json p = before;
        p[key] = v;
        return call(req("POST", "/api/frame/0/params", json{{"params", p}}.dump())).status;
    };
    for (double v : {1e308, -1e308, 1e6, 0.0, -5.0}) EXPECT_EQ(with("scale", v), 400) << v;
    for (double v : {1e308, 1e5, -1e5}) {
        EXPECT_EQ(with("tx", v), 400) << v;
        EXPECT_EQ(with("ty", v), 400) << v;
    }
    for (double v : {181.0, -400.0, 1e308}) {
        EXPECT_EQ(with("rx", v), 400) << v;
        EXPECT_EQ(with("ry", v), 400) << v;
        EXPECT_EQ(with("rz", v), 400) << v;
    }
    json p = before;
    if (!p["alpha"].empty()) {
        p["alpha"][0] = 1e308;
        EXPECT_EQ(call(req("POST", "/api/frame/0/params", json{{"params", p}}.dump())).status, 400);
    }
    EXPECT_EQ(json::parse(call(req("GET", "/api/frame/0")).body)["params"], before);
    // In range: stored, and the frame can be accepted and saved whole.
    EXPECT_EQ(with("rx", 30.0), 200);
    EXPECT_EQ(call(req("POST", "/api/frame/0/status", R"({"status": "accepted"})")).status, 200);
    EXPECT_EQ(call(req("POST", "/api/save", "{}")).status, 200);
    EXPECT_TRUE(fs::exists(dir_ / "fit/franck_00000.gsa"));
}

// ---- Reviewing a tracked take (issue 21 item 8)
// ------------------------------------------------------------- A 24-frame take of Talking Face (frames
// 300-323) tracked with the generic IMM bundle (the generic_model artefact: a model of other people, so every
// frame is tracked worse than 0.05 of the error measure), both by `facecap track` and by facecapd on host-sim
// recording its frames; the actor's training fits are `facecap adapt`'s of frames 0:500:50 and tf.fcm is
// trained on them.

namespace {

namespace ft = facecap::tracker;

struct TakeData {
    fs::path dir, fit, model, generic, take, track, session, no_frames;
};

bool run(const std::vector<std::string>& argv, const fs::path& log) {
    std::string cmd;
    for (const auto& a : argv) cmd += "'" + a + "' ";
    cmd += "> '" + log.string() + "' 2>&1";
    return std::system(cmd.c_str()) == 0;
}

std::string stamp_of(const fs::path& p) {
    return std::to_string(fs::last_write_time(p).time_since_epoch().count());
}

// One host-sim take of the take's frames with `record_frames`; its session folder.
fs::path record_session(const TakeData& t, const std::string& name, const std::string& record_frames) {
    const fs::path sessions = t.dir / name;
    fs::remove_all(sessions);
    std::vector<std::string> args = {FACECAP_FACECAPD,
                                     "--board",
                                     (facecap::test::source_dir() / "board/boards/host-sim.yaml").string(),
                                     "--sessions",
                                     sessions.string(),
                                     "--virtual-time"};
    // Its own socket and models folder, no network peers; the take's frames, the generic model.
    for (const std::string& kv : {"model.path=" + t.generic.string(), "camera.sim.path=" + (t.take / "images").string(),
                                  "gpio.sim.socket=" + (t.dir / (name + ".sock")).string(),
                                  "models.dir=" + (t.dir / "models").string(), std::string("downstream.modbus.enabled=false"),
                                  std::string("downstream.udp.enabled=false"), std::string("control.modbus.enabled=false"),
                                  "record.frames=" + record_frames})
        args.insert(args.end(), {"--set", kv});
    const bool ok = run(args, t.dir / (name + ".log"));
    if (!ok) return {};
    for (const auto& e : fs::directory_iterator(sessions))
        if (e.is_directory()) return e.path();
    return {};
}

// Made once per build tree (every test is its own process) under a lock, again when facecap or facecapd
// changed.
std::string make_take_data(TakeData& t) {
    const fs::path tf = facecap::test::data_dir() / "talking_face";
    t.dir = FACECAP_STUDIO_TAKE_CACHE;
    t.fit = t.dir / "fit";
    t.model = t.dir / "tf.fcm";
    t.generic = FACECAP_GENERIC_MODEL;
    t.take = t.dir / "take";
    t.track = t.dir / "trk";
    const std::string stamp =
        stamp_of(FACECAP_CLI) + " " + stamp_of(FACECAP_FACECAPD) + " " + stamp_of(t.generic);
    const fs::path done = t.dir / "done";
    if (fs::exists(done) && facecap::test::read_file(done) == stamp) {
        t.session = t.dir / "sessions_y4m" / facecap::test::read_file(t.dir / "session_y4m");
        t.no_frames = t.dir / "sessions_none" / facecap::test::read_file(t.dir / "session_none");
        return {};
    }
    fs::remove_all(t.fit);
    fs::remove_all(t.take);
    fs::create_directories(t.take / "images");
    fs::create_directories(t.take / "points");
    for (int i = 300; i < 324; ++i) {
        const std::string s = "franck_00" + std::to_string(i);
        fs::create_symlink(tf / "images" / (s + ".jpg"), t.take / "images" / (s + ".jpg"));
        fs::create_symlink(tf / "points" / (s + ".pts"), t.take / "points" / (s + ".pts"));
    }
    const std::string cli = FACECAP_CLI;
    if (!run({cli, "adapt", "--sequence", tf.string(), "--frames", "0:500:50", "--out", t.fit.string(),
              "--no-overlays"},
             t.dir / "adapt.log") ||
        !run({cli, "train", "--sequence", tf.string(), "--fits", t.fit.string(), "--frames", "0:500:50",
              "--out", t.model.string(), "--name", "tf"},
             t.dir / "train.log") ||
        !run({cli, "track", "--sequence", t.take.string(), "--model", t.generic.string(), "--out",
              t.track.string(), "--init", "landmarks"},
             t.dir / "track.log"))
        return "a facecap command failed: see the logs in " + t.dir.string();
    t.session = record_session(t, "sessions_y4m", "y4m");
    t.no_frames = record_session(t, "sessions_none", "none");
    if (t.session.empty() || t.no_frames.empty())
        return "facecapd failed: see " + t.dir.string() + "/sessions_*.log";
    std::ofstream(t.dir / "session_y4m") << t.session.filename().string();
    std::ofstream(t.dir / "session_none") << t.no_frames.filename().string();
    std::ofstream(done) << stamp;
    return {};
}

const TakeData* take_data(std::string& error) {
    static TakeData t;
    static std::string made = "not yet";
    if (made == "not yet") {
        fs::create_directories(FACECAP_STUDIO_TAKE_CACHE);
        const int lock = ::open((fs::path(FACECAP_STUDIO_TAKE_CACHE) / "lock").c_str(),
                                O_CREAT | O_RDWR | O_CLOEXEC, 0644);
        ::flock(lock, LOCK_EX);
        made = make_take_data(t);
        ::flock(lock, LOCK_UN);
        ::close(lock);
    }
    error = made;
    return made.empty() ? &t : nullptr;
}

std::vector<std::string> lines(const fs::path& file) {
    std::ifstream in(file);
    std::vector<std::string> out;
    for (std::string l; std::getline(in, l);)
        if (!l.empty()) out.push_back(l);
    return out;
}

Eigen::Matrix2Xd vertices_of(const json& frame) {
    Eigen::Matrix2Xd v(2, static_cast<Eigen::Index>(frame["vertices"].size()));
    for (Eigen::Index i = 0; i < v.cols(); ++i) {
        v(0, i) = frame["vertices"][static_cast<std::size_t>(i)][0].get<double>();
        v(1, i) = frame["vertices"][static_cast<std::size_t>(i)][1].get<double>();
    }
    return v;
}

ft::FaceParams params_of(const json& frame) {
    ft::FaceParams p;
    const json& j = frame["params"];
    p.pose.rx = j["rx"], p.pose.ry = j["ry"], p.pose.rz = j["rz"];
    p.pose.scale = j["scale"], p.pose.tx = j["tx"], p.pose.ty = j["ty"];
    p.alpha = j["alpha"].get<std::vector<double>>();
    return p;
}

// vertices.csv of a track output: stem -> 2 x 113.
std::map<std::string, Eigen::Matrix2Xd> track_vertices(const fs::path& csv) {
    std::map<std::string, Eigen::Matrix2Xd> out;
    const auto all = lines(csv);
    for (std::size_t i = 1; i < all.size(); ++i) {
        const auto f = facecap::tools::split_csv(all[i]);
        Eigen::Matrix2Xd v(2, static_cast<Eigen::Index>((f.size() - 1) / 2));
        for (Eigen::Index k = 0; k < v.cols(); ++k) {
            v(0, k) = std::stod(f[static_cast<std::size_t>(1 + 2 * k)]);
            v(1, k) = std::stod(f[static_cast<std::size_t>(2 + 2 * k)]);
        }
        out[f[0]] = v;
    }
    return out;
}

class StudioTake : public ::testing::Test {
  protected:
    void SetUp() override {
        FACECAP_REQUIRE_DATA("talking_face/images/franck_00323.jpg");
        FACECAP_REQUIRE_DATA("imm_face_db/01-1m.asf");
        std::string error;
        data_ = take_data(error);
        ASSERT_NE(data_, nullptr) << error;
        dir_ = facecap::test::fresh_temp_dir();
    }
    // A studio on `take` with fit folder dir_/name: a copy of the training fits unless `empty`.
    void open(facecap::tools::studio::Take take, const std::string& name = "fit", bool empty = false) {
        api_.reset();
        studio_.reset();
        fit_ = dir_ / name;
        if (!empty && !fs::exists(fit_)) fs::copy(data_->fit, fit_, fs::copy_options::recursive);
        StudioOptions o;
        o.out = fit_.string();
        o.wfm = (facecap::test::data_dir() / "candide3/candide3.wfm").string();
        o.training = (facecap::test::data_dir() / "talking_face").string();
        o.self_exe = FACECAP_CLI;
        studio_ = std::make_unique<Studio>(o, std::move(take));
        api_ = std::make_unique<Api>(*studio_, make_token(), kPort);
    }
    facecap::tools::studio::Take track_take() const {
        return facecap::tools::studio::load_track_take(data_->track, data_->take, data_->generic.string());
    }
    HttpReply call(const std::string& method, const std::string& path, const std::string& body = {}) const {
        HttpRequest r;
        r.method = method;
        r.path = path;
        r.host = "127.0.0.1:" + std::to_string(kPort);
        r.token_header = api_->token();
        r.body = body;
        if (method == "POST") r.content_type = "application/json";
        return api_->handle(r);
    }
    json ok(const std::string& method, const std::string& path, const std::string& body = {}) const {
        const HttpReply rep = call(method, path, body);
        EXPECT_EQ(rep.status, 200) << method << " " << path << ": " << rep.body;
        return json::parse(rep.body);
    }
    json wait_for_training() const {
        for (int i = 0; i < 600; ++i) {
            const json s = ok("GET", "/api/train");
            if (s["state"] != "running") return s;
            std::this_thread::sleep_for(std::chrono::milliseconds(200));
        }
        return ok("GET", "/api/train");
    }
    const TakeData* data_ = nullptr;
    fs::path dir_, fit_;
    std::unique_ptr<Studio> studio_;
    std::unique_ptr<Api> api_;
};

}  // namespace

TEST_F(StudioTake, TrackTakeTimelineAndMeshAreTheTrackedOnes) {
    open(track_take(), "empty", true);  // no persons.yaml: the frames are shown with the bundle's shape
    const json s = ok("GET", "/api/session");
    EXPECT_EQ(s["mode"], "take");
    ASSERT_EQ(s["frames"].size(), 24u);
    const json t = ok("GET", "/api/take");
    EXPECT_EQ(t["kind"], "track");
    ASSERT_EQ(t["frames"].size(), 24u);
    const facecap::tools::TrackTable table = facecap::tools::read_track_table(data_->track / "params.csv");
    const ft::ModelBundle generic = ft::load_bundle(data_->generic);
    for (std::size_t i = 0; i < 24; ++i) {
        const json& f = t["frames"][i];
        EXPECT_EQ(f["stem"], "franck_00" + std::to_string(300 + i));
        EXPECT_EQ(f["state"], table.states[i]);
        EXPECT_EQ(f["residual"].get<double>(), table.residual[i]);
        const auto& v = generic.views[static_cast<std::size_t>(f["view"].get<int>())];
        EXPECT_NEAR(f["relative"].get<double>(), table.residual[i] / (v.cx * v.train_residual), 1e-9);
    }
    // The worst first: every frame with a fit, by falling relative residual.
    ASSERT_EQ(t["worst"].size(), 24u);
    for (std::size_t k = 1; k < 24; ++k)
        EXPECT_GE(t["frames"][t["worst"][k - 1].get<std::size_t>()]["relative"].get<double>(),
                  t["frames"][t["worst"][k].get<std::size_t>()]["relative"].get<double>());
    // Each frame starts from its tracked parameters: its mesh is the track's vertices.csv (6-decimal rows).
    const auto tracked = track_vertices(data_->track / "vertices.csv");
    for (int i : {0, 11, 23}) {
        const json f = ok("GET", "/api/frame/" + std::to_string(i));
        EXPECT_EQ(f["source"], "track");
        EXPECT_EQ(f["track"]["state"], table.states[static_cast<std::size_t>(i)]);
        EXPECT_FALSE(f["added"].get<bool>());
        const Eigen::Matrix2Xd v = vertices_of(f);
        const Eigen::Matrix2Xd& want = tracked.at(f["stem"].get<std::string>());
        ASSERT_EQ(v.cols(), want.cols());
        EXPECT_LT((v - want).cwiseAbs().maxCoeff(), 0.01) << f["stem"];
    }
}

TEST_F(StudioTake, CorrectedFrameIsAddedToTheTrainingSetAndRetrainingUsesIt) {
    open(track_take());
    const json t = ok("GET", "/api/take");
    const std::size_t worst = t["worst"][0];
    const std::string stem = t["frames"][worst]["stem"];
    const std::string path = "/api/frame/" + std::to_string(worst);
    const ft::Landmarks truth = ft::read_pts(data_->take / "points" / (stem + ".pts"));
    const json before = ok("GET", path);
    const Eigen::Matrix2Xd vb = vertices_of(before);
    const double error_before = ft::score_frame(&vb, truth).error;
    // The generic model's fit, shown with the actor's shape: 0.049 (0.063 with the generic shape, eval's).
    EXPECT_GT(error_before, 0.04) << "the generic model tracks " << stem << " badly";
    // The person corrects it: every point onto its ground-truth position.
    const json session = ok("GET", "/api/session");
    json targets = json::array();
    for (const auto& p : session["points"]) {
        const Eigen::Vector2d q = truth.points.at(p["landmark"].get<std::size_t>());
        targets.push_back({{"x", q.x()}, {"y", q.y()}, {"pinned", true}});
    }
    const json fitted = ok("POST", path + "/fit", json{{"targets", targets}}.dump());
    const Eigen::Matrix2Xd va = vertices_of(fitted);
    const double error_after = ft::score_frame(&va, truth).error;
    EXPECT_LT(error_after, std::min(0.03, 0.6 * error_before))
        << "corrected " << error_before << " -> " << error_after;
    std::printf("%s: error %.4f as tracked, %.4f corrected\n", stem.c_str(), error_before, error_after);
    // Added: its .gsa, .pts and image in the fit folder, the training set is the 10 training frames plus it.
    const json added = ok("POST", path + "/add", "{}");
    EXPECT_TRUE(added["added"].get<bool>());
    EXPECT_EQ(added["status"], "accepted");
    EXPECT_TRUE(fs::exists(fit_ / (stem + ".gsa")));
    const ft::Landmarks pts = ft::read_pts(fit_ / (stem + ".pts"));
    for (const auto& p : session["points"]) {
        const std::size_t lm = p["landmark"];
        EXPECT_LT((pts.points.at(lm) - truth.points.at(lm)).norm(), 1e-3) << p["name"];
    }
    const cv::Mat image = facecap::hal::read_luma(fit_ / "take" / (stem + ".pgm"));
    EXPECT_EQ(
        cv::norm(image, facecap::hal::read_luma(data_->take / "images" / (stem + ".jpg")), cv::NORM_INF),
        0.0);
    std::vector<std::string> want = lines(fit_ / "accepted.txt");
    ASSERT_EQ(want.size(), 11u);
    EXPECT_EQ(want.back(), stem);
    EXPECT_TRUE(ok("GET", "/api/take")["frames"][worst]["added"].get<bool>());

    // Train: `facecap train` on --training's 10 frames and the added one.
    EXPECT_EQ(ok("POST", "/api/train", R"({"name": "tf_take"})")["frames"], 11);
    const json done = wait_for_training();
    ASSERT_EQ(done["state"], "done") << done.dump();
    EXPECT_EQ(done["views"][0]["images"], 11);
    EXPECT_EQ(done["frames"].back(), stem);
    ASSERT_EQ(done["residuals"].size(), 1u);
    EXPECT_EQ(done["residuals"][0]["stem"], stem);
    const ft::ModelBundle retrained = ft::load_bundle(fit_ / "tf_take.fcm");
    EXPECT_EQ(retrained.views[0].images, 11);
    // The added frame's texture is in the new model: at its corrected parameters it is explained better than
    // by tf.fcm, trained on the same 10 frames without it.
    const ft::ModelBundle without = ft::load_bundle(data_->model);
    const ft::FaceParams p = params_of(fitted);
    const double e_with =
        ft::residual_energy(retrained.views[0], image,
                            ft::ShapedModel(retrained.model, retrained.base(), retrained.selection), p);
    const double e_without = ft::residual_energy(
        without.views[0], image, ft::ShapedModel(without.model, without.base(), without.selection), p);
    EXPECT_LT(e_with, 0.8 * e_without) << e_with << " vs " << e_without;
    std::printf("%s: residual %.4g in the retrained model, %.4g in the one without it\n", stem.c_str(),
                e_with, e_without);

    // A new studio on the same folder: the added frame comes back as saved, its points pinned.
    open(track_take());
    const json again = ok("GET", path);
    EXPECT_EQ(again["source"], "gsa");
    EXPECT_TRUE(again["added"].get<bool>());
    for (const auto& tg : again["targets"]) EXPECT_TRUE(tg["pinned"].get<bool>());
    EXPECT_EQ(ok("GET", "/api/frame/" + std::to_string(worst == 0 ? 1 : 0))["source"], "track");
}

TEST_F(StudioTake, SessionTakeIsItsRecordedFramesRowsAndModel) {
    open(facecap::tools::studio::load_session_take(data_->session, ""));
    const json t = ok("GET", "/api/take");
    EXPECT_EQ(t["kind"], "session");
    EXPECT_EQ(t["model"], data_->generic.string());  // from the manifest
    ASSERT_EQ(t["frames"].size(), 24u);
    const auto rows = facecap::session::read_rows_file(data_->session / "frames.csv");
    ASSERT_EQ(rows.size(), 24u);
    const ft::ModelBundle generic = ft::load_bundle(data_->generic);
    const ft::ShapedModel shaped(generic.model, generic.base(), generic.selection);
    for (std::size_t i = 0; i < 24; ++i) {
        EXPECT_EQ(t["frames"][i]["stem"], rows[i].stem);
        EXPECT_EQ(t["frames"][i]["seq"], rows[i].seq);
        EXPECT_EQ(t["frames"][i]["state"], "tracking");
        EXPECT_EQ(t["frames"][i]["residual"].get<double>(), static_cast<double>(rows[i].residual));
    }
    // Frame 5 is the recorded luma with the row's mesh (shown with the fit folder's person shape, which the
    // generic model does not have: compared with a fresh folder's studio, which uses the bundle's).
    open(facecap::tools::studio::load_session_take(data_->session, ""), "empty", true);
    const json f = ok("GET", "/api/frame/5");
    ft::FaceParams p;
    p.pose = {rows[5].rx, rows[5].ry, rows[5].rz, rows[5].scale, rows[5].tx, rows[5].ty};
    p.alpha.assign(rows[5].au.begin(), rows[5].au.end());
    EXPECT_LT((vertices_of(f) - shaped.project(p)).cwiseAbs().maxCoeff(), 0.01);
    ok("POST", "/api/frame/5/add", "{}");
    facecap::hal::Y4mReader y4m(data_->session / "frames.y4m");
    cv::Mat luma;
    for (int k = 0; k <= 5; ++k) ASSERT_TRUE(y4m.read(luma));
    EXPECT_EQ(cv::norm(luma, facecap::hal::read_luma(fit_ / "take" / (rows[5].stem + ".pgm")), cv::NORM_INF),
              0.0);
}

TEST_F(StudioTake, BadTakesAndRequestsAreRefusedNamingTheProblem) {
    using facecap::tools::studio::load_session_take;
    using facecap::tools::studio::load_track_take;
    auto message = [](auto&& f) {
        try {
            f();
        } catch (const std::exception& e) {
            return std::string(e.what());
        }
        return std::string("no error");
    };
    EXPECT_NE(message([&] { load_session_take(data_->no_frames, ""); }).find("record.frames"),
              std::string::npos);
    EXPECT_NE(message([&] { load_session_take(dir_, ""); }).find("manifest.yaml"), std::string::npos);
    EXPECT_NE(
        message([&] { load_session_take(data_->session, (dir_ / "none.fcm").string()); }).find("none.fcm"),
        std::string::npos);
    EXPECT_NE(message([&] { load_session_take(data_->session, data_->model.string()); }).find("CRC-32"),
              std::string::npos);
    EXPECT_NE(
        message([&] { load_track_take(dir_, data_->take, data_->generic.string()); }).find("params.csv"),
        std::string::npos);
    // A take row whose frame is not in --sequence names the stem.
    fs::create_directories(dir_ / "few/images");
    fs::create_symlink(data_->take / "images/franck_00300.jpg", dir_ / "few/images/franck_00300.jpg");
    EXPECT_NE(message([&] {
                  load_track_take(data_->track, dir_ / "few", data_->generic.string());
              }).find("franck_00301"),
              std::string::npos);

    open(track_take());
    // The new endpoints pass the same checks: token, Origin, content type; bad indices and a training studio.
    HttpRequest r;
    r.method = "POST";
    r.path = "/api/frame/0/add";
    r.host = "127.0.0.1:" + std::to_string(kPort);
    r.content_type = "application/json";
    r.body = "{}";
    EXPECT_EQ(api_->handle(r).status, 403);  // no token
    r.token_header = api_->token();
    r.origin = "http://evil.example";
    EXPECT_EQ(api_->handle(r).status, 403);
    r.origin.clear();
    r.content_type = "text/plain";
    EXPECT_EQ(api_->handle(r).status, 415);
    r.method = "GET";
    r.path = "/api/take";
    r.token_header = "0123";
    EXPECT_EQ(api_->handle(r).status, 403);
    EXPECT_EQ(call("POST", "/api/frame/24/add", "{}").status, 404);
    EXPECT_EQ(call("GET", "/api/frame/0/add").status, 405);
    EXPECT_FALSE(fs::exists(fit_ / "take"));
    // Train without --training while the fit folder has training frames of another sequence: refused, naming
    // it.
    StudioOptions o;
    o.out = fit_.string();
    o.wfm = (facecap::test::data_dir() / "candide3/candide3.wfm").string();
    o.self_exe = FACECAP_CLI;
    Studio st(o, track_take());
    Api api(st, make_token(), kPort);
    HttpRequest t = r;
    t.method = "POST";
    t.path = "/api/frame/3/add";
    t.content_type = "application/json";
    t.token_header = api.token();
    EXPECT_EQ(api.handle(t).status, 200);
    t.path = "/api/train";
    t.body = R"({"name": "x"})";
    const HttpReply refused = api.handle(t);
    EXPECT_EQ(refused.status, 422);
    EXPECT_NE(refused.body.find("--training"), std::string::npos) << refused.body;
}

TEST_F(StudioApi, TakeEndpointsNeedATake) {
    EXPECT_EQ(call(req("GET", "/api/take")).status, 400);
    const HttpReply rep = call(req("POST", "/api/frame/0/add", "{}"));
    EXPECT_EQ(rep.status, 400);
    EXPECT_NE(rep.body.find("--track or --session"), std::string::npos) << rep.body;
    EXPECT_EQ(json::parse(call(req("GET", "/api/session")).body)["mode"], "training");
}
