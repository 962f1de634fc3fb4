// UdpSender: each packet image as one UDP datagram to host:port.
#pragma once

#include <string>
#include <vector>

#include "facecap/downstream/transport.hpp"

namespace facecap::downstream {

struct UdpConfig {
    std::string host = "127.0.0.1";  // IPv4 address or name of the receiver
    int port = 0;                    // 1..65535
};

class UdpSender final : public Transport {
  public:
    explicit UdpSender(UdpConfig config);  // throws std::invalid_argument on a bad port or empty host
    ~UdpSender() override;
    std::string name() const override;
    bool connect() override;
    void disconnect() override;
    bool connected() const override { return fd_ >= 0; }
    // Non-blocking: a full socket buffer or an ICMP "port unreachable" costs this datagram only.
    bool send(const std::vector<std::uint8_t>& bytes) override;
    std::string last_error() const override { return last_error_; }

  private:
    const UdpConfig config_;
    int fd_ = -1;
    std::string last_error_;
};

}  // namespace facecap::downstream
