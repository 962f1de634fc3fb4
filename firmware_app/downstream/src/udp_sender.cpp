// UdpSender: a connected, non-blocking IPv4 datagram socket.
#include "facecap/downstream/udp_sender.hpp"

#include <netdb.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace facecap::downstream {

UdpSender::UdpSender(UdpConfig config, std::shared_ptr<const SchemaRegistry> schemas,
                     std::chrono::milliseconds schema_interval)
    : config_(std::move(config)), schemas_(std::move(schemas)), schema_interval_(schema_interval) {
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
    announced_.reset();  // a new socket announces its schema again
}

// Datagrams waiting from the receiver (a connected socket gets its peer's only): true if one asks for the
// schema. FIONREAD first, so a pending ICMP error stays for the next send to report.
bool UdpSender::schema_requested() {
    bool asked = false;
    std::array<std::uint8_t, 64> buffer;
    for (int i = 0; i < 8; ++i) {
        int waiting = 0;
        if (::ioctl(fd_, FIONREAD, &waiting) != 0 || waiting <= 0) break;
        const ssize_t n = ::recv(fd_, buffer.data(), buffer.size(), MSG_DONTWAIT);
        if (n < 0) break;
        if (n >= 4 && ((std::uint32_t{buffer[0]} << 24) | (std::uint32_t{buffer[1]} << 16) |
                       (std::uint32_t{buffer[2]} << 8) | buffer[3]) == kSchemaRequest)
            asked = true;
    }
    return asked;
}

void UdpSender::announce_schema(std::uint32_t schema_id) {
    const auto now = std::chrono::steady_clock::now();
    const bool asked = schema_requested();
    if (!announced_ || announced_->id() != schema_id) {
        announced_ = schemas_->find(schema_id);
        if (!announced_) return;  // not published (cannot happen for the unit's own packets)
    } else if (!asked && now - announced_at_ < schema_interval_) {
        return;
    }
    const auto& d = announced_->datagram();
    if (::send(fd_, d.data(), d.size(), MSG_DONTWAIT | MSG_NOSIGNAL) == static_cast<ssize_t>(d.size()))
        ++schemas_sent_;
    announced_at_ = now;  // a failed announcement is retried with the next interval, not per packet
}

bool UdpSender::send(const std::vector<std::uint8_t>& bytes) {
    if (fd_ < 0) {
        last_error_ = name() + ": not connected";
        return false;
    }
    if (schemas_)
        if (const auto pre = read_v2_preamble(bytes)) announce_schema(pre->schema_id);
    const ssize_t n = ::send(fd_, bytes.data(), bytes.size(), MSG_DONTWAIT | MSG_NOSIGNAL);
    if (n == static_cast<ssize_t>(bytes.size())) return true;
    last_error_ = name() + ": " + (n < 0 ? std::strerror(errno) : "short datagram");
    return false;  // the socket stays usable: UDP has no connection to lose
}

}  // namespace facecap::downstream
