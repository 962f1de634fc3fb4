// ControlServer: the unit's Modbus TCP server: status in input registers, start/stop/metadata/model control
// in holding registers (register maps in docs/protocol.md). Runs on its own thread.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "facecap/downstream/packet.hpp"
#include "facecap/downstream/schema.hpp"

namespace facecap::downstream {

// Holding registers (FC03 read, FC06/FC16 write). Everything else refuses writes with exception 02.
namespace control_reg {
inline constexpr int kCommand = 0;  // write kCommandStart / kCommandStop; reads the last accepted command
inline constexpr int kSelectModel =
    1;  // write a model index (< model count); reads the last accepted, 0xFFFF none
inline constexpr int kScene = 16;  // 16 registers = 32 bytes of text each, 2 per register, high byte first,
inline constexpr int kTake = 32;   //   NUL-padded
inline constexpr int kActor = 48;
inline constexpr int kTextRegisters = 16;
inline constexpr int kCount = 64;  // holding registers 0..63 exist (2..15 read as 0 and are not writable)
inline constexpr std::uint16_t kCommandStart = 1;
inline constexpr std::uint16_t kCommandStop = 2;
inline constexpr std::uint16_t kCommandTrainingStart = 3;  // start a training take (luma for enrolment)
}  // namespace control_reg

// Input registers (FC04). 32-bit values: two registers, high word first; floats are IEEE-754 float32.
namespace status_reg {
inline constexpr int kMapVersion = 0;     // u16, 1
inline constexpr int kUnitId = 1;         // u16
inline constexpr int kRunning = 2;        // u16, 1 while a session runs
inline constexpr int kFrameState = 3;     // u16, FrameState of the latest frame
inline constexpr int kSessionId = 4;      // u32
inline constexpr int kFramesTracked = 6;  // u32 (saturating)
inline constexpr int kFramesDropped = 8;  // u32 (saturating)
inline constexpr int kFps = 10;           // f32, frames per second
inline constexpr int kLatencyP50 = 12;    // f32, ms
inline constexpr int kLatencyP99 = 14;    // f32, ms
inline constexpr int kLastResidual = 16;  // f32
inline constexpr int kFreeDiskMib = 18;   // u32, MiB (saturating)
inline constexpr int kModelCount = 20;    // u16
inline constexpr int kActiveModel = 21;   // u16, 0xFFFF none
inline constexpr int kTakeKind = 22;      // u16, 0 tracking take, 1 training take (current or last take)
inline constexpr int kModelState = 23;    // u16, kModelStateReady or kModelStateNone
inline constexpr int kModelNames =
    32;  // model i's name at kModelNames + 16 * i, 32 bytes like the text fields
inline constexpr int kModelNameRegisters = 16;
inline constexpr int kMaxModels = 16;
inline constexpr int kCount = kModelNames + kMaxModels * kModelNameRegisters;  // 288
inline constexpr std::uint16_t kMapVersionValue = 1;   // packet version 1 selected: no schema block
inline constexpr std::uint16_t kMapVersionSchema = 2;  // packet version 2: the schema block (schema_reg) too
inline constexpr std::uint16_t kModelStateReady = 0;  // a model is loaded or selected: takes track
inline constexpr std::uint16_t kModelStateNone = 1;   // no model yet: tracking takes are refused
}  // namespace status_reg

// Modbus exception codes the server answers with.
namespace modbus_exception {
inline constexpr std::uint8_t kIllegalFunction = 0x01;
inline constexpr std::uint8_t kIllegalDataAddress = 0x02;
inline constexpr std::uint8_t kIllegalDataValue = 0x03;
inline constexpr std::uint8_t kServerDeviceFailure = 0x04;  // the ControlHandler refused the action
}  // namespace modbus_exception

// What the app publishes; copied into the input registers at every read.
struct StatusSnapshot {
    bool running = false;
    FrameState frame_state = FrameState::Lost;  // of the latest frame
    std::uint32_t session_id = 0;
    std::uint64_t frames_tracked = 0;
    std::uint64_t frames_dropped = 0;
    float fps = 0;
    float latency_p50_ms = 0;
    float latency_p99_ms = 0;
    float last_residual = 0;
    std::uint64_t free_disk_bytes = 0;
    int active_model = -1;  // index into the set_models() list, -1 none
    std::uint16_t take_kind = 0;  // 0 tracking take, 1 training take
    bool no_model = false;        // the unit has no model yet (register MODEL_STATE)
};

// Receives accepted control writes. Called ON THE SERVER THREAD, one call at a time, while the client waits
// for its answer: implementations must be thread-safe with respect to the rest of the app and return quickly
// (post the request to the app and return). Returning false answers the write with exception 04 and leaves
// that register unchanged.
class ControlHandler {
  public:
    virtual ~ControlHandler() = default;
    virtual bool on_start() = 0;
    virtual bool on_stop() = 0;
    virtual bool on_metadata(const std::string& scene, const std::string& take, const std::string& actor) = 0;
    virtual bool on_select_model(int index) = 0;
    // COMMAND 3. Default: refused (exception 04).
    virtual bool on_start_training() { return false; }
};

// The IPv4 clients a ControlServer admits: addresses or networks ("192.168.1.7", "192.168.1.0/24", any prefix
// 0..32). An empty list admits every client.
class AllowList {
  public:
    AllowList() = default;
    // Throws std::invalid_argument naming a bad entry.
    explicit AllowList(const std::vector<std::string>& entries);
    bool admits(std::uint32_t ipv4_host_order) const;
    bool admits_everyone() const;  // empty, or an entry with prefix 0 (0.0.0.0/0)

  private:
    struct Net {
        std::uint32_t network = 0, mask = 0;  // host order
    };
    std::vector<Net> nets_;
};

struct ControlServerConfig {
    std::string bind_address = "127.0.0.1";  // IPv4; "0.0.0.0" for every interface
    int port = 502;                          // 0: any free port (see ControlServer::port())
    // IPv4 addresses or networks ("192.168.1.7", "192.168.1.0/24") allowed to connect. Empty: every
    // client. A client not on the list is disconnected at accept, before any of its bytes is read.
    std::vector<std::string> allow_list;
    std::uint16_t unit_id = 0;                      // the facecap unit id shown in status register 1
    // Further connections are closed at accept, unless a connected client has been silent (no request
    // pending) for at least frame_timeout: the longest silent one is closed to make room.
    int max_clients = 4;
    std::chrono::milliseconds frame_timeout{1000};  // a request not complete by then closes its connection
    std::chrono::milliseconds idle_timeout{60000};  // a connection silent this long is closed
    // Packet version 2: the current take's schema in input registers schema_reg::kBase.. (MAP_VERSION 2).
    // Null (version 1): no such block (exception 02), MAP_VERSION 1.
    std::shared_ptr<const SchemaRegistry> schemas;
};

struct ControlServerStats {
    std::uint64_t accepted = 0;    // connections accepted
    std::uint64_t refused = 0;     // connections closed at accept (allow-list, max_clients)
    std::uint64_t evicted = 0;     // silent clients closed to make room for a new connection
    std::uint64_t requests = 0;    // complete requests answered
    std::uint64_t exceptions = 0;  // of them, answered with an exception
    std::uint64_t malformed = 0;   // connections closed for a broken frame or a timeout
};

class ControlServer {
  public:
    // Validates the configuration and listens (throws std::invalid_argument for a bad setting and
    // std::runtime_error naming address:port when it cannot listen), then starts the server thread.
    // `handler` must outlive the server.
    ControlServer(ControlServerConfig config, ControlHandler& handler);
    ~ControlServer();  // stop()
    ControlServer(const ControlServer&) = delete;
    ControlServer& operator=(const ControlServer&) = delete;

    int port() const;  // the port listened on (the chosen one when configured with 0)

    // Thread-safe, cheap (a copy under a mutex); never waits for a client.
    void update_status(const StatusSnapshot& status);
    // The models offered for selection (file names from /var/lib/facecap/models). At most kMaxModels
    // (std::invalid_argument otherwise); names longer than 32 bytes are truncated in the registers.
    void set_models(std::vector<std::string> names);

    ControlServerStats stats() const;
    void stop();  // closes every connection and joins; idempotent

    // The request handler without a socket (tests, fuzzing): answers the complete Modbus TCP requests in
    // `stream` as the server thread would and appends the replies; false where the server would close the
    // connection. Touches the holding registers the server thread owns: only while no client is connected.
    bool answer_stream(std::span<const std::uint8_t> stream, std::vector<std::uint8_t>& replies);

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace facecap::downstream
