// A Unix-domain control socket with a line protocol: "<command> [args]\n" in, one reply line out. facecapd's
// operator channel on the simulated board (gpio.sim.socket): the daemon owns it and registers its commands
// (commands.cpp); the HAL knows nothing of it.
#pragma once

#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>
#include <string_view>
#include <thread>

namespace facecap::control {

class ControlSocketError : public std::runtime_error {
  public:
    using std::runtime_error::runtime_error;
};

// Listens on an AF_UNIX stream socket at `path` and answers each line from its own thread. A handler
// gets the text after the command word and returns the reply without the newline. Built in: "help".
// Unknown commands get "error unknown command '<word>'".
class ControlSocket {
  public:
    using Handler = std::function<std::string(std::string_view args)>;

    // Removes a stale socket at `path` (never another kind of file), binds, listens and starts serving.
    // Throws ControlSocketError naming the path and the reason.
    explicit ControlSocket(const std::filesystem::path& path);
    ~ControlSocket();  // stops serving and removes the socket file
    ControlSocket(const ControlSocket&) = delete;
    ControlSocket& operator=(const ControlSocket&) = delete;

    // Adds or replaces a command (a word of [a-z0-9_-]); handlers run on the socket's thread.
    void add_command(const std::string& name, Handler handler);
    const std::filesystem::path& path() const { return path_; }
    // The reply to one request line (without its newline) as the socket's thread sends it: the reply has
    // no newline, a handler's exception becomes "error <what>". Public for tests and the fuzz target.
    std::string dispatch(const std::string& line);

  private:
    void serve();

    std::filesystem::path path_;
    int listen_fd_ = -1;
    int wake_fd_ = -1;
    std::mutex mu_;
    std::map<std::string, Handler> handlers_;
    std::thread thread_;
};

// Client side, for tests and tools: connects, sends `line` + "\n", returns the reply line. Throws
// ControlSocketError when the socket is absent or no reply comes within timeout_ms (real time).
std::string control_socket_request(const std::filesystem::path& path, const std::string& line,
                                   int timeout_ms = 2000);

}  // namespace facecap::control
