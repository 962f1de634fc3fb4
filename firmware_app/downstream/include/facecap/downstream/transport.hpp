// Transport: one downstream link (Modbus TCP/RTU client, UDP) that a SenderThread drives from its own thread.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace facecap::downstream {

// Used by exactly one thread at a time (its SenderThread); implementations need not be thread-safe.
// Every call returns within the transport's configured timeouts: none may block indefinitely.
class Transport {
  public:
    virtual ~Transport() = default;
    // Short human-readable name for logs and summary.json, e.g. "modbus-tcp 127.0.0.1:502".
    virtual std::string name() const = 0;
    // Opens the link; true when send() may be tried. Called again (with backoff) after a failure.
    virtual bool connect() = 0;
    virtual void disconnect() = 0;
    virtual bool connected() const = 0;
    // Sends one packet image. True when it was delivered (Modbus: acknowledged by the peer; UDP: handed to
    // the kernel). On false, connected() tells whether the link is still usable or must be reopened.
    virtual bool send(const std::vector<std::uint8_t>& bytes) = 0;
    // What went wrong last (connect or send), for logs.
    virtual std::string last_error() const = 0;
};

}  // namespace facecap::downstream
