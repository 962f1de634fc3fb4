// libFuzzer target: the Modbus TCP control/status server's request handler (framing, FC03/04/06/16,
// register writes reaching the ControlHandler), through ControlServer::answer_stream: no socket.
#include <cstdlib>

#include "facecap/downstream/control_server.hpp"
#include "fuzz_util.hpp"

namespace ds = facecap::downstream;

namespace {
// Accepts every action, as the daemon's handler would when idle; checks what reaches it.
struct Handler final : ds::ControlHandler {
    bool on_start() override { return true; }
    bool on_stop() override { return true; }
    bool on_metadata(const std::string& scene, const std::string& take, const std::string& actor) override {
        if (scene.size() > 32 || take.size() > 32 || actor.size() > 32) std::abort();
        return true;
    }
    bool on_select_model(int index) override {
        if (index < 0 || index >= 3) std::abort();  // only listed models may be selected
        return true;
    }
    bool on_start_training() override { return true; }
};

ds::ControlServer& server() {
    static Handler handler;
    static ds::ControlServer s = [] {
        ds::ControlServerConfig c;
        c.port = 0;
        return ds::ControlServer(c, handler);
    }();
    return s;
}
}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
    server().set_models({"alpha.fcm", "beta.fcm", "gamma.fcm"});
    return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    std::vector<std::uint8_t> replies;
    server().answer_stream(std::span(data, size), replies);
    // Every reply is a whole Modbus TCP frame: MBAP length matching its PDU, protocol 0.
    std::size_t at = 0;
    while (at < replies.size()) {
        if (replies.size() - at < 9) std::abort();
        const std::size_t length = (std::size_t{replies[at + 4]} << 8) | replies[at + 5];
        if (replies[at + 2] != 0 || replies[at + 3] != 0 || length < 3 || at + 6 + length > replies.size())
            std::abort();
        at += 6 + length;
    }
    return 0;
}
