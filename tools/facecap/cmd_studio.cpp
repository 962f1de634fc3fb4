// `facecap studio`: the browser tool for correcting training fits, served on 127.0.0.1 (cpp-httplib).
// JSON API under /api (docs/studio.md); the page (tools/facecap/studio/) is embedded at build time.
#include <pthread.h>
#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <thread>

#include "commands.hpp"
#include "studio_session.hpp"
// After Eigen: httplib.h pulls in <resolv.h>, whose `_res` macro breaks Eigen headers included after it.
#include <httplib.h>

namespace facecap::tools {
namespace studio {
struct Asset {
    const char* path;
    const char* type;
    const unsigned char* data;
    std::size_t size;
};
extern const Asset kAssets[];
extern const std::size_t kAssetCount;
}  // namespace studio

namespace {
namespace fs = std::filesystem;
using studio::json;
using studio::StudioError;

struct Options {
    studio::StudioOptions s;
    int port = 8765;
};

void send_json(httplib::Response& res, const json& j, int status = 200) {
    res.status = status;
    res.set_header("Cache-Control", "no-store");
    res.set_content(j.dump(), "application/json");
}

// Runs a handler; a refused request or an unexpected error becomes {"error": ...} with a status, the server
// goes on.
template <typename F>
void guarded(httplib::Response& res, F&& f) {
    try {
        f();
    } catch (const StudioError& e) {
        send_json(res, {{"error", e.what()}}, e.status());
    } catch (const std::exception& e) {
        send_json(res, {{"error", e.what()}}, 500);
    }
}

json body_of(const httplib::Request& req) {
    try {
        return json::parse(req.body.empty() ? std::string("{}") : req.body);
    } catch (const json::parse_error& e) {
        throw StudioError(400, std::string("malformed JSON in the request body: ") + e.what());
    }
}

int index_of(const httplib::Request& req) {
    try {
        return std::stoi(req.matches[1].str());
    } catch (const std::exception&) {
        throw StudioError(404, "bad frame index '" + req.matches[1].str() + "'");
    }
}

int run(Options o) {
    if (o.s.self_exe.empty()) {
        std::error_code ec;
        o.s.self_exe = fs::read_symlink("/proc/self/exe", ec).string();
    }
    studio::Studio st(o.s);

    // SIGINT/SIGTERM end the server cleanly: blocked here, taken by a waiting thread.
    sigset_t set;
    sigemptyset(&set);
    sigaddset(&set, SIGINT);
    sigaddset(&set, SIGTERM);
    pthread_sigmask(SIG_BLOCK, &set, nullptr);

    httplib::Server svr;
    svr.set_payload_max_length(1 << 20);
    for (std::size_t i = 0; i < studio::kAssetCount; ++i) {
        const studio::Asset& a = studio::kAssets[i];
        svr.Get(a.path, [&a](const httplib::Request&, httplib::Response& res) {
            res.set_header("Cache-Control", "no-store");
            res.set_content(reinterpret_cast<const char*>(a.data), a.size, a.type);
        });
    }
    svr.Get("/api/session", [&](const httplib::Request&, httplib::Response& res) {
        guarded(res, [&] { send_json(res, st.session()); });
    });
    svr.Get(R"(/api/frame/(-?\d+))", [&](const httplib::Request& req, httplib::Response& res) {
        guarded(res, [&] {
            const json j = st.frame(index_of(req));
            send_json(res, j, j.contains("error") ? 422 : 200);
        });
    });
    svr.Get(R"(/api/frame/(-?\d+)/image)", [&](const httplib::Request& req, httplib::Response& res) {
        guarded(res, [&] {
            const auto jpeg = st.frame_jpeg(index_of(req));
            res.set_header("Cache-Control", "no-store");
            res.set_content(reinterpret_cast<const char*>(jpeg.data()), jpeg.size(), "image/jpeg");
        });
    });
    auto post = [&](const char* what, json (studio::Studio::*fn)(int, const json&)) {
        svr.Post(std::string(R"(/api/frame/(-?\d+)/)") + what,
                 [&st, fn](const httplib::Request& req, httplib::Response& res) {
                     guarded(res, [&] { send_json(res, (st.*fn)(index_of(req), body_of(req))); });
                 });
    };
    post("fit", &studio::Studio::fit);
    post("params", &studio::Studio::set_params);
    post("status", &studio::Studio::set_status);
    svr.Post(R"(/api/frame/(-?\d+)/reset)", [&](const httplib::Request& req, httplib::Response& res) {
        guarded(res, [&] { send_json(res, st.reset(index_of(req))); });
    });
    svr.Post("/api/save", [&](const httplib::Request&, httplib::Response& res) {
        guarded(res, [&] { send_json(res, st.save()); });
    });
    svr.Post("/api/train", [&](const httplib::Request& req, httplib::Response& res) {
        guarded(res, [&] { send_json(res, st.start_train(body_of(req))); });
    });
    svr.Get("/api/train", [&](const httplib::Request&, httplib::Response& res) {
        guarded(res, [&] { send_json(res, st.train_status()); });
    });
    svr.set_error_handler([](const httplib::Request& req, httplib::Response& res) {
        if (!res.body.empty()) return;
        if (res.status == 404)
            send_json(res, {{"error", "no such page or API: " + req.path}}, 404);
        else
            send_json(res,
                      {{"error",
                        "HTTP " + std::to_string(res.status) + " for " + req.method + " " + req.path +
                            " (the request was refused by the HTTP layer; a POST needs a Content-Length)"}},
                      res.status);
    });

    const int port = o.port == 0 ? svr.bind_to_any_port("127.0.0.1")
                                 : (svr.bind_to_port("127.0.0.1", o.port) ? o.port : -1);
    if (port < 0)
        throw std::runtime_error("cannot listen on 127.0.0.1:" + std::to_string(o.port) + " (port in use?)");
    std::printf("studio: %zu frames from %s, fits in %s\nstudio: listening on http://127.0.0.1:%d/\n",
                st.session()["frames"].size(), o.s.sequence.c_str(), o.s.out.c_str(), port);
    std::fflush(stdout);

    std::thread stopper([&] {
        int sig = 0;
        sigwait(&set, &sig);
        svr.stop();
    });
    svr.listen_after_bind();
    // Ended by a signal (the stopper has returned) or by a failure of the listener: wake the stopper then.
    if (stopper.joinable()) {
        pthread_kill(stopper.native_handle(), SIGTERM);
        stopper.join();
    }
    std::printf("studio: stopped\n");
    return 0;
}

}  // namespace

void register_studio(CLI::App& app, std::function<int()>& action) {
    auto o = std::make_shared<Options>();
    auto* c = app.add_subcommand(
        "studio", "Browser tool (127.0.0.1) to correct fits of training frames, save and train");
    c->add_option("--sequence", o->s.sequence, "DIR (images/ + points/, or flat) or a .y4m file")->required();
    c->add_option("--out", o->s.out, "fit folder: <stem>.gsa, <stem>.pts, persons.yaml, accepted.txt")
        ->required();
    c->add_option("--port", o->port, "TCP port on 127.0.0.1 (0: any free port)")->check(CLI::Range(0, 65535));
    c->add_option("--model", o->s.model, "model bundle (.fcm) for the automatic first fit");
    auto* fr = c->add_option("--frames", o->s.frames,
                             "START:STOP:STEP by position in the sorted stems (STOP exclusive)");
    c->add_option("--list", o->s.list, "file of stems, one per line")->excludes(fr);
    c->add_option("--wfm", o->s.wfm, "CANDIDE-3 model")->default_val(default_wfm());
    c->callback([o, &action] { action = [o] { return run(*o); }; });
}

}  // namespace facecap::tools
