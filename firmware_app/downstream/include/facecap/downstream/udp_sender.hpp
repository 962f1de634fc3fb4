// UdpSender: each packet image as one UDP datagram to host:port.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "facecap/downstream/schema.hpp"
#include "facecap/downstream/transport.hpp"

namespace facecap::downstream {

struct UdpConfig {
    std::string host = "127.0.0.1";  // IPv4 address or name of the receiver
    int port = 0;                    // 1..65535
};

class UdpSender final : public Transport {
  public:
    // Throws std::invalid_argument on a bad port or empty host. With `schemas`, the schema datagram of
    // version-2 packets goes out before the first packet of each schema, again every `schema_interval` and
    // when the receiver asks (an "FCSQ" datagram to the unit's port).
    explicit UdpSender(UdpConfig config, std::shared_ptr<const SchemaRegistry> schemas = nullptr,
                       std::chrono::milliseconds schema_interval = std::chrono::milliseconds(1000));
    ~UdpSender() override;
    std::string name() const override;
    bool connect() override;
    void disconnect() override;
    bool connected() const override { return fd_ >= 0; }
    // Non-blocking: a full socket buffer or an ICMP "port unreachable" costs this datagram only.
    bool send(const std::vector<std::uint8_t>& bytes) override;
    std::string last_error() const override { return last_error_; }
    std::uint64_t schemas_sent() const { return schemas_sent_; }  // schema datagrams handed to the kernel

  private:
    void announce_schema(std::uint32_t schema_id);
    bool schema_requested();

    const UdpConfig config_;
    const std::shared_ptr<const SchemaRegistry> schemas_;
    const std::chrono::milliseconds schema_interval_;
    int fd_ = -1;
    std::string last_error_;
    std::shared_ptr<const PacketSchema> announced_;  // the schema last sent
    std::chrono::steady_clock::time_point announced_at_{};
    std::uint64_t schemas_sent_ = 0;
};

}  // namespace facecap::downstream
