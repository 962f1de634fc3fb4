// The AF_UNIX control socket: one thread polls the listener, its clients and a wake-up eventfd.
#include "facecap/control/control_socket.hpp"

#include <poll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <cstring>
#include <vector>

namespace facecap::control {
namespace {

constexpr std::size_t kMaxLine = 1024;

sockaddr_un address_of(const std::filesystem::path& path) {
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    const std::string p = path.string();
    if (p.empty() || p.size() >= sizeof(addr.sun_path))
        throw ControlSocketError("control socket " + p + ": path must be 1.." +
                                 std::to_string(sizeof(addr.sun_path) - 1) + " characters");
    std::memcpy(addr.sun_path, p.c_str(), p.size() + 1);
    return addr;
}

bool send_all(int fd, const std::string& s) {
    std::size_t off = 0;
    while (off < s.size()) {
        const ssize_t n = ::send(fd, s.data() + off, s.size() - off, MSG_NOSIGNAL);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) return false;
        off += static_cast<std::size_t>(n);
    }
    return true;
}

}  // namespace

ControlSocket::ControlSocket(const std::filesystem::path& path) : path_(path) {
    const sockaddr_un addr = address_of(path);
    struct stat st {};
    if (::lstat(path.c_str(), &st) == 0) {
        if (!S_ISSOCK(st.st_mode))
            throw ControlSocketError("control socket " + path.string() +
                                     ": exists and is not a socket; not replacing it");
        ::unlink(path.c_str());  // stale socket of an earlier run
    }
    listen_fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
    if (listen_fd_ < 0)
        throw ControlSocketError("control socket " + path.string() + ": socket: " + std::strerror(errno));
    if (::bind(listen_fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0 ||
        ::listen(listen_fd_, 8) != 0) {
        const std::string why = std::strerror(errno);
        ::close(listen_fd_);
        throw ControlSocketError("control socket " + path.string() + ": cannot listen: " + why);
    }
    wake_fd_ = ::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
    if (wake_fd_ < 0) {
        ::close(listen_fd_);
        ::unlink(path.c_str());
        throw ControlSocketError("control socket " + path.string() + ": eventfd: " + std::strerror(errno));
    }
    handlers_["help"] = [this](std::string_view) {
        std::lock_guard lock(mu_);
        std::string names;
        for (const auto& [name, h] : handlers_) names += (names.empty() ? "" : " ") + name;
        return "commands: " + names;
    };
    thread_ = std::thread([this] { serve(); });
}

ControlSocket::~ControlSocket() {
    const std::uint64_t one = 1;
    [[maybe_unused]] const ssize_t n = ::write(wake_fd_, &one, sizeof one);
    if (thread_.joinable()) thread_.join();
    ::close(wake_fd_);
    ::close(listen_fd_);
    ::unlink(path_.c_str());
}

void ControlSocket::add_command(const std::string& name, Handler handler) {
    if (name.empty()) throw std::invalid_argument("control socket: empty command name");
    for (char c : name)
        if (!(std::islower(static_cast<unsigned char>(c)) || std::isdigit(static_cast<unsigned char>(c)) ||
              c == '_' || c == '-'))
            throw std::invalid_argument("control socket: bad command name '" + name + "'");
    std::lock_guard lock(mu_);
    handlers_[name] = std::move(handler);
}

std::string ControlSocket::dispatch(const std::string& raw) {
    std::string line = raw;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const std::size_t start = line.find_first_not_of(' ');
    if (start == std::string::npos) return "error empty command";
    const std::size_t end = line.find(' ', start);
    const std::string word = line.substr(start, end == std::string::npos ? std::string::npos : end - start);
    std::string args;
    if (end != std::string::npos) {
        const std::size_t a = line.find_first_not_of(' ', end);
        if (a != std::string::npos) args = line.substr(a);
    }
    Handler h;
    {
        std::lock_guard lock(mu_);
        if (auto it = handlers_.find(word); it != handlers_.end()) h = it->second;
    }
    if (!h) return "error unknown command '" + word + "' (try help)";
    try {
        std::string reply = h(args);
        for (char& c : reply)
            if (c == '\n') c = ' ';
        return reply;
    } catch (const std::exception& e) {
        return std::string("error ") + e.what();
    }
}

void ControlSocket::serve() {
    struct Client {
        int fd;
        std::string buffer;
    };
    std::vector<Client> clients;
    for (;;) {
        std::vector<pollfd> fds{{wake_fd_, POLLIN, 0}, {listen_fd_, POLLIN, 0}};
        for (const auto& c : clients) fds.push_back({c.fd, POLLIN, 0});
        if (::poll(fds.data(), fds.size(), -1) < 0) {
            if (errno == EINTR) continue;
            break;
        }
        if (fds[0].revents) break;
        // Only the clients that were polled have an entry in fds; one accepted below waits for the next poll.
        const std::size_t polled = fds.size() - 2;
        if (fds[1].revents & POLLIN) {
            const int fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_CLOEXEC | SOCK_NONBLOCK);
            if (fd >= 0) clients.push_back({fd, {}});
        }
        for (std::size_t i = 0; i < polled; ++i) {
            const short rev = fds[i + 2].revents;
            if (!rev) continue;
            Client& c = clients[i];
            bool close_it = false;
            char buf[512];
            const ssize_t n = ::recv(c.fd, buf, sizeof buf, 0);
            if (n <= 0) {
                close_it = !(n < 0 && (errno == EAGAIN || errno == EINTR));
            } else {
                c.buffer.append(buf, static_cast<std::size_t>(n));
                std::size_t nl = 0;
                while (!close_it && (nl = c.buffer.find('\n')) != std::string::npos) {
                    const std::string line = c.buffer.substr(0, nl);
                    c.buffer.erase(0, nl + 1);
                    close_it = !send_all(c.fd, dispatch(line) + "\n");
                }
                if (c.buffer.size() > kMaxLine) {
                    send_all(c.fd, "error line too long\n");
                    close_it = true;
                }
            }
            if (close_it) {
                ::close(c.fd);
                c.fd = -1;
            }
        }
        std::erase_if(clients, [](const Client& c) { return c.fd < 0; });
    }
    for (const auto& c : clients) ::close(c.fd);
}

std::string control_socket_request(const std::filesystem::path& path, const std::string& line,
                                   int timeout_ms) {
    const sockaddr_un addr = address_of(path);
    const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (fd < 0)
        throw ControlSocketError("control socket " + path.string() + ": socket: " + std::strerror(errno));
    if (::connect(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
        const std::string why = std::strerror(errno);
        ::close(fd);
        throw ControlSocketError("control socket " + path.string() + ": cannot connect: " + why);
    }
    if (!send_all(fd, line + "\n")) {
        ::close(fd);
        throw ControlSocketError("control socket " + path.string() + ": send failed");
    }
    std::string reply;
    for (;;) {
        pollfd p{fd, POLLIN, 0};
        const int r = ::poll(&p, 1, timeout_ms);
        if (r < 0 && errno == EINTR) continue;
        if (r <= 0) {
            ::close(fd);
            throw ControlSocketError("control socket " + path.string() + ": no reply to '" + line + "'");
        }
        char buf[256];
        const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
        if (n <= 0) break;
        reply.append(buf, static_cast<std::size_t>(n));
        if (const auto nl = reply.find('\n'); nl != std::string::npos) {
            reply.resize(nl);
            ::close(fd);
            return reply;
        }
    }
    ::close(fd);
    throw ControlSocketError("control socket " + path.string() + ": connection closed before a reply");
}

}  // namespace facecap::control
