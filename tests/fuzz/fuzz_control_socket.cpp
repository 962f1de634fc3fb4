// libFuzzer target: the control socket's line parser (ControlSocket::dispatch, no client) with the daemon's
// `take` argument parser behind it (parse_take_arguments, then printable_log_line as the log writes it).
// One request line per input line; one reply line per request line.
#include <cstdlib>

#include "controller.hpp"
#include "facecap/control/control_socket.hpp"
#include "fuzz_util.hpp"

namespace fd = facecap::daemon;

namespace {
bool printable(std::string_view s) {
    for (const char c : s)
        if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) return false;
    return true;
}

std::string take_command(std::string_view args) {
    const facecap::session::TakeMetadata t = fd::parse_take_arguments(args, {"scene", "1", "actor"});
    if (t.scene.size() > 32 || t.take.size() > 32 || t.actor.size() > 32) std::abort();
    const std::string logged = fd::printable_log_line("take: " + t.scene + " " + t.take + " " + t.actor);
    if (!printable(logged)) std::abort();  // text from a client never reaches the journal raw
    return "ok " + logged;
}

facecap::control::ControlSocket& socket_under_test() {
    static facecap::control::ControlSocket s(facecap::fuzz::scratch_dir() / "control.sock");
    static const bool added = [] {
        s.add_command("take", take_command);
        s.add_command("start", [](std::string_view) { return std::string("ok"); });
        return true;
    }();
    (void)added;
    return s;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    std::string_view all = facecap::fuzz::as_text(data, size);
    while (!all.empty()) {
        const auto nl = all.find('\n');
        const std::string line(all.substr(0, nl));
        const std::string reply = socket_under_test().dispatch(line);
        if (reply.empty() || reply.find('\n') != std::string::npos) std::abort();
        if (nl == std::string_view::npos) break;
        all.remove_prefix(nl + 1);
    }
    return 0;
}
