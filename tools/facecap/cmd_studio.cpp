// `facecap studio`: the browser tool for correcting training fits, served on 127.0.0.1 (cpp-httplib).
// JSON API under /api (docs/studio.md); the page (tools/facecap/studio/) is embedded at build time.
#include <pthread.h>
#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <optional>
#include <thread>

#include "commands.hpp"
#include "studio_http.hpp"
#include "studio_session.hpp"
#include "studio_take.hpp"
// After Eigen: httplib.h pulls in <resolv.h>, whose `_res` macro breaks Eigen headers included after it.
#include <httplib.h>

namespace facecap::tools {
namespace {
namespace fs = std::filesystem;

struct Options {
    studio::StudioOptions s;
    std::string track, session;  // reviewing a tracked take
    int port = 8765;
};

// Usage (exit 2): training frames need --sequence; a take is --track with --sequence and --model, or
// --session alone.
void check_options(const Options& o) {
    if (o.track.empty() && o.session.empty()) {
        if (o.s.sequence.empty())
            throw CLI::RequiredError("--sequence (or --track / --session to review a take)");
        if (!o.s.training.empty()) throw CLI::ValidationError("--training", "only with --track or --session");
        return;
    }
    if (!o.s.frames.empty() || !o.s.list.empty())
        throw CLI::ValidationError("--frames/--list",
                                   "not with --track or --session (the take's frames are shown)");
    if (!o.track.empty() && o.s.sequence.empty())
        throw CLI::RequiredError("--sequence (the frames the --track take was tracked on)");
    if (!o.track.empty() && o.s.model.empty())
        throw CLI::RequiredError("--model (the bundle the --track take was tracked with)");
    if (!o.session.empty() && !o.s.sequence.empty())
        throw CLI::ValidationError("--sequence",
                                   "not with --session (its frames are the session's recorded ones)");
}

// The take to review, none for training frames.
std::optional<studio::Take> open_take(const Options& o) {
    if (!o.track.empty()) return studio::load_track_take(o.track, o.s.sequence, o.s.model);
    if (!o.session.empty()) return studio::load_session_take(o.session, o.s.model);
    return std::nullopt;
}

studio::HttpRequest request_of(const httplib::Request& req) {
    studio::HttpRequest r;
    r.method = req.method;
    r.path = req.path;
    r.host = req.get_header_value("Host");
    r.origin = req.get_header_value("Origin");
    r.content_type = req.get_header_value("Content-Type");
    r.token_header = req.get_header_value("X-Facecap-Token");
    r.token_query = req.get_param_value("token");
    r.body = req.body;
    return r;
}

void send(httplib::Response& res, const studio::HttpReply& reply) {
    res.status = reply.status;
    res.set_header("Cache-Control", "no-store");
    res.set_header("X-Content-Type-Options", "nosniff");
    res.set_header("X-Frame-Options", "DENY");
    res.set_content(reply.body, reply.content_type);
}

int run(Options o) {
    if (o.s.self_exe.empty()) {
        std::error_code ec;
        o.s.self_exe = fs::read_symlink("/proc/self/exe", ec).string();
    }
    studio::Studio st(o.s, open_take(o));

    // SIGINT/SIGTERM end the server cleanly: blocked here, taken by a waiting thread.
    sigset_t set;
    sigemptyset(&set);
    sigaddset(&set, SIGINT);
    sigaddset(&set, SIGTERM);
    pthread_sigmask(SIG_BLOCK, &set, nullptr);

    httplib::Server svr;
    svr.set_payload_max_length(1 << 20);
    const int port = o.port == 0 ? svr.bind_to_any_port("127.0.0.1")
                                 : (svr.bind_to_port("127.0.0.1", o.port) ? o.port : -1);
    if (port < 0)
        throw std::runtime_error("cannot listen on 127.0.0.1:" + std::to_string(o.port) + " (port in use?)");
    const studio::Api api(st, studio::make_token(), port);
    // Every request goes through Api::handle (Host, Origin, token and content-type checks, then the route).
    // Registered as the handler of every path for each method, not as a pre-routing handler: httplib reads
    // a request's body only after pre-routing, so a POST would reach the API without it.
    const auto handler = [&api](const httplib::Request& req, httplib::Response& res) {
        send(res, api.handle(request_of(req)));
    };
    const std::string any_path = R"([\s\S]*)";
    svr.Get(any_path, handler);
    svr.Post(any_path, handler);
    svr.Put(any_path, handler);
    svr.Patch(any_path, handler);
    svr.Delete(any_path, handler);
    svr.Options(any_path, handler);
    // What the HTTP layer itself refuses (no Content-Length, too large, unparsable request line).
    svr.set_error_handler([](const httplib::Request& req, httplib::Response& res) {
        if (!res.body.empty()) return;
        send(res, {res.status, "application/json",
                   studio::dump_json({{"error", "HTTP " + std::to_string(res.status) + " for " + req.method + " " +
                                                    req.path +
                                                    " (refused by the HTTP layer; a POST needs a Content-Length)"}})});
    });
    svr.set_exception_handler([](const httplib::Request&, httplib::Response& res, std::exception_ptr) {
        send(res, {500, "application/json", studio::dump_json({{"error", "internal error"}})});
    });

    const studio::json session = st.session();
    if (session.contains("take"))
        std::printf("studio: %s take %s, %zu frames (model %s), fits in %s\n",
                    session["take"]["kind"].get<std::string>().c_str(),
                    session["take"]["path"].get<std::string>().c_str(), session["frames"].size(),
                    session["model"].get<std::string>().c_str(), o.s.out.c_str());
    else
        std::printf("studio: %zu frames from %s, fits in %s\n", session["frames"].size(),
                    o.s.sequence.c_str(), o.s.out.c_str());
    std::printf("studio: listening on http://127.0.0.1:%d/\n", port);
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
        "studio",
        "Browser tool (127.0.0.1) to correct fits of training frames or of a tracked take, save and train");
    c->add_option(
        "--sequence", o->s.sequence,
        "DIR (images/ + points/, or flat) or a .y4m file; with --track, the frames it was tracked on");
    c->add_option("--out", o->s.out, "fit folder: <stem>.gsa, <stem>.pts, persons.yaml, accepted.txt")
        ->required();
    auto* track =
        c->add_option("--track", o->track, "review a take: a folder written by `facecap track` (params.csv)");
    c->add_option("--session", o->session,
                  "review a take: a session folder facecapd recorded with its frames (record.frames)")
        ->excludes(track);
    c->add_option(
        "--training", o->s.training,
        "reviewing a take: the sequence of the training fits in --out, for Train (with the frames added)");
    c->add_option("--port", o->port, "TCP port on 127.0.0.1 (0: any free port)")->check(CLI::Range(0, 65535));
    c->add_option(
        "--model", o->s.model,
        "model bundle (.fcm) for the automatic first fit; with --track the bundle it was tracked with, "
        "with --session instead of the manifest's");
    auto* fr = c->add_option("--frames", o->s.frames,
                             "START:STOP:STEP by position in the sorted stems (STOP exclusive)");
    c->add_option("--list", o->s.list, "file of stems, one per line")->excludes(fr);
    c->add_option("--wfm", o->s.wfm, "CANDIDE-3 model")->default_val(default_wfm());
    c->callback([o, &action] {
        check_options(*o);
        action = [o] { return run(*o); };
    });
}

}  // namespace facecap::tools
