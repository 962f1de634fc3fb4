// The downstream transports of a DaemonConfig, each on its own sender thread.
#pragma once

#include <memory>
#include <vector>

#include "daemon_config.hpp"
#include "facecap/downstream/sender_thread.hpp"
#include "pipeline.hpp"

namespace facecap::daemon {

struct Transports {
    std::vector<std::unique_ptr<downstream::SenderThread>> senders;
    std::vector<SenderRef> refs;  // the same senders, named for the pipeline and summary.json
    // Packet version 2: the takes' schemas (the UDP sender announces them, the Modbus server serves them).
    std::shared_ptr<downstream::SchemaRegistry> schemas;

    void stop();  // drains and joins every sender (idempotent)
};

// Opens the enabled transports. Lossless replay runs faster than real time: the TCP and UDP senders then
// wait (bounded) for room rather than drop, as the frame queue does; RTU keeps its rate rule (it sends the
// newest by design). Throws what the transports throw for a bad address or device.
Transports make_transports(const DaemonConfig& config);

}  // namespace facecap::daemon
