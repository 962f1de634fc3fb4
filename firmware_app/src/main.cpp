// facecapd: the capture-unit daemon (camera -> tracker -> recorder and downstream transports).
#include <signal.h>

#include <cstdio>
#include <exception>

#include <CLI/CLI.hpp>

#include "daemon.hpp"
#include "facecap/hal/camera.hpp"
#include "facecap/hal/exit_code.hpp"

namespace {
// `facecapd --list-cameras`: each camera's id, model and modes, libcamera's first, then V4L2 nodes.
int list_cameras() {
    int n = 0;
    for (const char* backend : {"libcamera", "v4l2"}) {
        try {
            for (const auto& c : facecap::hal::list_cameras(backend)) {
                std::printf("%d : %s [%s] (%s)\n", n++, c.model.empty() ? "?" : c.model.c_str(), c.id.c_str(),
                            c.backend.c_str());
                for (const auto& m : c.modes) std::printf("    %s\n", m.c_str());
            }
        } catch (const std::exception& e) {
            std::fprintf(stderr, "facecapd: %s cameras: %s\n", backend, e.what());
        }
    }
    if (n == 0) std::printf("No cameras available!\n");
    return n == 0 ? facecap::kExitFailure : facecap::kExitOk;
}
}  // namespace

int main(int argc, char** argv) {
    facecap::daemon::DaemonArgs args;
    CLI::App app{"facecapd: marker-less facial capture unit daemon (docs/daemon.md)"};
    bool list = false;
    app.add_flag("--list-cameras", list, "print each camera's id, model and modes (libcamera, V4L2), then exit");
    app.add_flag("--list-sessions", args.list_sessions,
                 "print the takes in the sessions folder (status, kind, frames, size, fetched), then exit");
    app.add_option("--mark-fetched", args.mark_fetched,
                   "record that the host has a copy of take ID (retention may then remove it), then exit")
        ->excludes("--list-sessions");
    app.add_option("--board", args.board_file, "board file (board/boards/*.yaml, /etc/facecap/board.yaml)")
        ->excludes("--list-cameras");
    app.add_option("--set", args.overrides, "override a board key: KEY=VALUE (repeatable)");
    app.add_option("--sessions", args.sessions, "sessions folder (default: the board's sessions.dir)");
    app.add_flag("--check-config", args.check_config,
                 "validate the board file, load the model and probe the camera, GPIO and serial devices the "
                 "board names (one line each), then exit");
    app.add_flag("--offline", args.offline, "with --check-config: the files only, no device is opened (CI)")
        ->needs("--check-config");
    app.add_flag("--virtual-time", args.virtual_time,
                 "sim only: run the sim camera and GPIO on a virtual clock (lossless, for tests)");
    app.add_option("--init", args.init, "tracker start of each take: auto | mean | gsa:FILE (default: tracker.init)");
    app.add_option("--min-free-mib", args.min_free_mib,
                   "free disk space a take needs, MiB (default: sessions.min_free_mib)");
    app.add_option("--frame-queue", args.frame_queue,
                   "frames waiting for the tracker before the oldest is dropped")
        ->default_val(16)
        ->check(CLI::Range(1, 1024));
    app.set_version_flag("--version", "facecapd " FACECAP_VERSION);
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {  // help and --version are "errors" with code 0
        return app.exit(e) == 0 ? facecap::kExitOk : facecap::kExitUsage;
    }
    if (list) return list_cameras();
    if (args.board_file.empty()) {
        std::fprintf(stderr, "facecapd: --board is required (or --list-cameras)\n%s", app.help().c_str());
        return facecap::kExitUsage;
    }

    // SIGINT/SIGTERM are taken synchronously by the main loop (sigtimedwait): blocked here, before any
    // thread exists, so every thread inherits the mask. A peer closing a socket must not kill us.
    sigset_t signals;
    sigemptyset(&signals);
    sigaddset(&signals, SIGINT);
    sigaddset(&signals, SIGTERM);
    pthread_sigmask(SIG_BLOCK, &signals, nullptr);
    signal(SIGPIPE, SIG_IGN);

    try {
        return facecap::daemon::run_daemon(args);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "facecapd: fatal: %s\n", e.what());
        return facecap::kExitFailure;
    }
}
