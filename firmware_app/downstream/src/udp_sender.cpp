// UdpSender: a connected, non-blocking IPv4 datagram socket.
#include "facecap/downstream/udp_sender.hpp"

#include <netdb.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace facecap::downstream {

UdpSender::UdpSender(UdpConfig config) : config_(std::move(config)) {
    if (config_.host.empty()) throw std::invalid_argument("udp: host is empty");
    if (config_.port <= 0 || config_.port > 65535)
        throw std::invalid_argument("udp: port " + std::to_string(config_.port) + " is not 1..65535");
}

UdpSender::~UdpSender() {
    UdpSender::disconnect();
}

std::string UdpSender::name() const {
    return "udp " + config_.host + ":" + std::to_string(config_.port);
}

bool UdpSender::connect() {
    disconnect();
    addrinfo hints{};
    hints.ai_family = AF_INET;
    hints.ai_socktype = SOCK_DGRAM;
    addrinfo* found = nullptr;
    const std::string port = std::to_string(config_.port);
    if (const int rc = getaddrinfo(config_.host.c_str(), port.c_str(), &hints, &found); rc != 0) {
        last_error_ = name() + ": cannot resolve: " + gai_strerror(rc);
        return false;
    }
    const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
    if (fd < 0 || ::connect(fd, found->ai_addr, found->ai_addrlen) != 0) {
        last_error_ = name() + ": " + std::strerror(errno);
        if (fd >= 0) ::close(fd);
        freeaddrinfo(found);
        return false;
    }
    freeaddrinfo(found);
    fd_ = fd;
    return true;
}

void UdpSender::disconnect() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
}

bool UdpSender::send(const std::vector<std::uint8_t>& bytes) {
    if (fd_ < 0) {
        last_error_ = name() + ": not connected";
        return false;
    }
    const ssize_t n = ::send(fd_, bytes.data(), bytes.size(), MSG_DONTWAIT | MSG_NOSIGNAL);
    if (n == static_cast<ssize_t>(bytes.size())) return true;
    last_error_ = name() + ": " + (n < 0 ? std::strerror(errno) : "short datagram");
    return false;  // the socket stays usable: UDP has no connection to lose
}

}  // namespace facecap::downstream
