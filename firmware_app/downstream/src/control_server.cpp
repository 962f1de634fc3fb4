// ControlServer: a small non-blocking Modbus TCP server (own framing, poll loop) on its own thread.
#include "facecap/downstream/control_server.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cerrno>
#include <cstring>
#include <functional>
#include <mutex>
#include <span>
#include <stdexcept>
#include <thread>

#include "facecap/downstream/internal/big_endian.hpp"

namespace facecap::downstream {

using internal::load_be;
using internal::store_be;
using Clock = std::chrono::steady_clock;

namespace {

constexpr std::size_t kMbapSize = 7;      // transaction id, protocol id, length, unit id
constexpr std::size_t kMaxAduSize = 260;  // MBAP 7 + PDU 253

struct Client {
    int fd = -1;
    std::vector<std::uint8_t> buffer;  // bytes of the request being received
    Clock::time_point last_activity;   // last complete request (or accept)
    Clock::time_point frame_started;   // first byte of the pending request
};

void put_text(std::uint16_t* registers, int count, const std::string& text) {
    for (int i = 0; i < count; ++i) {
        const std::size_t k = 2 * static_cast<std::size_t>(i);
        const auto hi = k < text.size() ? static_cast<std::uint8_t>(text[k]) : 0;
        const auto lo = k + 1 < text.size() ? static_cast<std::uint8_t>(text[k + 1]) : 0;
        registers[i] = static_cast<std::uint16_t>((hi << 8) | lo);
    }
}

std::string get_text(const std::uint16_t* registers, int count) {
    std::string text;
    for (int i = 0; i < count; ++i) {
        for (const int shift : {8, 0}) {
            const char c = static_cast<char>((registers[i] >> shift) & 0xFF);
            if (c == '\0') return text;
            text += c;
        }
    }
    return text;
}

void put_u32(std::uint16_t* registers, std::uint64_t value) {
    const auto v = static_cast<std::uint32_t>(std::min<std::uint64_t>(value, 0xFFFFFFFFULL));
    registers[0] = static_cast<std::uint16_t>(v >> 16);
    registers[1] = static_cast<std::uint16_t>(v & 0xFFFF);
}

void put_f32(std::uint16_t* registers, float value) {
    put_u32(registers, std::bit_cast<std::uint32_t>(value));
}

}  // namespace

struct ControlServer::Impl {
    Impl(ControlServerConfig cfg, ControlHandler& h) : config(std::move(cfg)), handler(h) {}

    const ControlServerConfig config;
    ControlHandler& handler;
    AllowList allowed;
    int listen_fd = -1;
    int wake_read = -1, wake_write = -1;
    int bound_port = 0;

    mutable std::mutex mu;  // guards status, models and stats_
    StatusSnapshot status;
    std::vector<std::string> models;
    ControlServerStats stats_;

    // Server thread only.
    std::array<std::uint16_t, control_reg::kCount> holding{};
    std::vector<Client> clients;
    std::thread thread;
    std::mutex stop_mu;

    void listen_or_throw();
    void run();
    void accept_client();
    void evict_idle_client();
    bool read_client(Client& client);  // false: close it
    bool serve_frame(Client& client, std::span<const std::uint8_t> frame);
    std::size_t answer_frame(std::span<const std::uint8_t> frame, std::array<std::uint8_t, kMaxAduSize>& reply);
    // One function code's answer: the PDU after the function byte goes into `reply` from kMbapSize + 1, its
    // size into `reply_pdu`; returns the Modbus exception code, 0 for none.
    std::uint8_t read_registers(std::uint8_t function, std::span<const std::uint8_t> pdu,
                                std::array<std::uint8_t, kMaxAduSize>& reply, std::size_t& reply_pdu);
    std::uint8_t read_schema(int address, int quantity, std::array<std::uint8_t, kMaxAduSize>& reply,
                             std::size_t& reply_pdu);
    std::uint8_t write_single(std::span<const std::uint8_t> pdu, std::array<std::uint8_t, kMaxAduSize>& reply,
                              std::size_t& reply_pdu);
    std::uint8_t write_multiple(std::span<const std::uint8_t> pdu, std::array<std::uint8_t, kMaxAduSize>& reply,
                                std::size_t& reply_pdu);
    bool consume(std::vector<std::uint8_t>& buffer, const std::function<bool(std::span<const std::uint8_t>)>& serve);
    void fill_input(std::array<std::uint16_t, status_reg::kCount>& input);
    std::uint8_t write_registers(int address, std::span<const std::uint16_t> values);
    void count(std::uint64_t ControlServerStats::*field) {
        std::lock_guard lock(mu);
        ++(stats_.*field);
    }
};

void ControlServer::Impl::listen_or_throw() {
    const std::string where = config.bind_address + ":" + std::to_string(config.port);
    sockaddr_in address{};
    address.sin_family = AF_INET;
    address.sin_port = htons(static_cast<std::uint16_t>(config.port));
    if (inet_pton(AF_INET, config.bind_address.c_str(), &address.sin_addr) != 1)
        throw std::invalid_argument("control server: bind_address '" + config.bind_address +
                                    "' is not an IPv4 address");
    listen_fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
    const int one = 1;
    if (listen_fd < 0 || ::setsockopt(listen_fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one) != 0 ||
        ::bind(listen_fd, reinterpret_cast<sockaddr*>(&address), sizeof address) != 0 ||
        ::listen(listen_fd, 8) != 0) {
        const std::string reason = std::strerror(errno);
        if (listen_fd >= 0) ::close(listen_fd);
        listen_fd = -1;
        throw std::runtime_error("control server: cannot listen on " + where + ": " + reason);
    }
    socklen_t length = sizeof address;
    ::getsockname(listen_fd, reinterpret_cast<sockaddr*>(&address), &length);
    bound_port = ntohs(address.sin_port);
    int pipe_fds[2];
    if (::pipe2(pipe_fds, O_CLOEXEC | O_NONBLOCK) != 0) {
        ::close(listen_fd);
        throw std::runtime_error(std::string("control server: pipe: ") + std::strerror(errno));
    }
    wake_read = pipe_fds[0];
    wake_write = pipe_fds[1];
}

void ControlServer::Impl::run() {
    std::vector<pollfd> fds;
    for (;;) {
        // Deadlines: a pending request must complete within frame_timeout, a client must speak within
        // idle_timeout.
        const auto now = Clock::now();
        auto next_deadline = Clock::time_point::max();
        for (auto it = clients.begin(); it != clients.end();) {
            const auto deadline = it->buffer.empty() ? it->last_activity + config.idle_timeout
                                                     : it->frame_started + config.frame_timeout;
            if (now >= deadline) {
                count(&ControlServerStats::malformed);  // counted before the client can see the close
                ::close(it->fd);
                it = clients.erase(it);
                continue;
            }
            next_deadline = std::min(next_deadline, deadline);
            ++it;
        }
        int timeout_ms = -1;
        if (next_deadline != Clock::time_point::max())
            timeout_ms = static_cast<int>(
                std::chrono::duration_cast<std::chrono::milliseconds>(next_deadline - now).count() + 1);

        fds.assign({{wake_read, POLLIN, 0}, {listen_fd, POLLIN, 0}});
        for (const Client& client : clients) fds.push_back({client.fd, POLLIN, 0});
        if (::poll(fds.data(), fds.size(), timeout_ms) < 0) {
            if (errno == EINTR) continue;
            break;
        }
        if (fds[0].revents) break;  // stop()
        if (fds[1].revents & POLLIN) accept_client();
        // fds[2 + i] matches clients[i] as they were before accept_client() appended any.
        std::vector<int> to_close;
        for (std::size_t i = 2; i < fds.size(); ++i) {
            if (!fds[i].revents) continue;
            auto it = std::find_if(clients.begin(), clients.end(),
                                   [&](const Client& c) { return c.fd == fds[i].fd; });
            if (it != clients.end() && !read_client(*it)) to_close.push_back(it->fd);
        }
        for (const int fd : to_close) {
            ::close(fd);
            std::erase_if(clients, [fd](const Client& c) { return c.fd == fd; });
        }
    }
    for (const Client& client : clients) ::close(client.fd);
    clients.clear();
}

void ControlServer::Impl::accept_client() {
    sockaddr_in peer{};
    socklen_t length = sizeof peer;
    const int fd =
        ::accept4(listen_fd, reinterpret_cast<sockaddr*>(&peer), &length, SOCK_NONBLOCK | SOCK_CLOEXEC);
    if (fd < 0) return;
    const std::uint32_t peer_ip = ntohl(peer.sin_addr.s_addr);
    const bool on_list = peer.sin_family == AF_INET && allowed.admits(peer_ip);
    if (on_list && static_cast<int>(clients.size()) >= config.max_clients) evict_idle_client();
    if (!on_list || static_cast<int>(clients.size()) >= config.max_clients) {
        count(&ControlServerStats::refused);
        ::close(fd);
        return;
    }
    Client client;
    client.fd = fd;
    client.last_activity = Clock::now();
    client.buffer.reserve(kMaxAduSize);
    clients.push_back(std::move(client));
    count(&ControlServerStats::accepted);
}

// All slots taken: the client silent the longest (no request pending, silent for at least frame_timeout)
// makes room, so idle connections cannot lock the server for idle_timeout (issue 22).
void ControlServer::Impl::evict_idle_client() {
    const auto now = Clock::now();
    auto victim = clients.end();
    for (auto it = clients.begin(); it != clients.end(); ++it)
        if (it->buffer.empty() && it->last_activity + config.frame_timeout <= now &&
            (victim == clients.end() || it->last_activity < victim->last_activity))
            victim = it;
    if (victim == clients.end()) return;
    count(&ControlServerStats::evicted);
    ::close(victim->fd);
    clients.erase(victim);
}

bool ControlServer::Impl::read_client(Client& client) {
    std::uint8_t chunk[512];
    const ssize_t n = ::recv(client.fd, chunk, sizeof chunk, 0);
    if (n == 0) return false;  // closed by the client
    if (n < 0) return errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR;
    if (client.buffer.empty()) client.frame_started = Clock::now();
    client.buffer.insert(client.buffer.end(), chunk, chunk + n);
    return consume(client.buffer, [&](std::span<const std::uint8_t> frame) {
        if (!serve_frame(client, frame)) return false;
        client.last_activity = client.frame_started = Clock::now();
        return true;
    });
}

// Serves every complete request at the front of `buffer` and removes it; false when the bytes are not
// Modbus TCP (the connection is closed) or `serve` refused.
bool ControlServer::Impl::consume(std::vector<std::uint8_t>& buffer,
                                  const std::function<bool(std::span<const std::uint8_t>)>& serve) {
    while (buffer.size() >= kMbapSize) {
        const auto protocol = load_be<std::uint16_t>(buffer.data() + 2);
        const auto length = load_be<std::uint16_t>(buffer.data() + 4);  // unit id + PDU
        if (protocol != 0 || length < 2 || length > kMaxAduSize - 6) {  // not Modbus TCP: drop the connection
            count(&ControlServerStats::malformed);
            return false;
        }
        const std::size_t frame_size = 6 + static_cast<std::size_t>(length);
        if (buffer.size() < frame_size) break;
        if (!serve(std::span(buffer.data(), frame_size))) return false;
        buffer.erase(buffer.begin(), buffer.begin() + static_cast<std::ptrdiff_t>(frame_size));
    }
    return true;
}

bool ControlServer::answer_stream(std::span<const std::uint8_t> stream, std::vector<std::uint8_t>& replies) {
    std::vector<std::uint8_t> buffer(stream.begin(), stream.end());
    return impl_->consume(buffer, [&](std::span<const std::uint8_t> frame) {
        std::array<std::uint8_t, kMaxAduSize> reply;
        const std::size_t size = impl_->answer_frame(frame, reply);
        replies.insert(replies.end(), reply.begin(), reply.begin() + static_cast<std::ptrdiff_t>(size));
        return true;
    });
}

bool ControlServer::Impl::serve_frame(Client& client, std::span<const std::uint8_t> frame) {
    std::array<std::uint8_t, kMaxAduSize> reply;
    const std::size_t size = answer_frame(frame, reply);
    // A client that does not read its answers (socket buffer full) is dropped rather than waited for.
    return ::send(client.fd, reply.data(), size, MSG_DONTWAIT | MSG_NOSIGNAL) == static_cast<ssize_t>(size);
}

std::uint8_t ControlServer::Impl::read_registers(std::uint8_t function, std::span<const std::uint8_t> pdu,
                                                std::array<std::uint8_t, kMaxAduSize>& reply,
                                                std::size_t& reply_pdu) {
    const int limit = function == 0x03 ? control_reg::kCount : status_reg::kCount;
    if (pdu.size() != 5) return modbus_exception::kIllegalDataValue;
    const int address = load_be<std::uint16_t>(&pdu[1]), quantity = load_be<std::uint16_t>(&pdu[3]);
    if (quantity < 1 || quantity > 125) return modbus_exception::kIllegalDataValue;
    if (function == 0x04 && address >= schema_reg::kBase)
        return read_schema(address, quantity, reply, reply_pdu);
    if (address + quantity > limit) return modbus_exception::kIllegalDataAddress;
    std::array<std::uint16_t, status_reg::kCount> input;
    const std::uint16_t* source = holding.data();
    if (function == 0x04) {
        fill_input(input);
        source = input.data();
    }
    reply[kMbapSize + 1] = static_cast<std::uint8_t>(2 * quantity);
    for (int i = 0; i < quantity; ++i) store_be<std::uint16_t>(&reply[kMbapSize + 2 + 2 * i], source[address + i]);
    reply_pdu = 2 + 2 * static_cast<std::size_t>(quantity);
    return 0;
}

// The schema block (version 2 only): the current take's schema, zeros before the first take.
std::uint8_t ControlServer::Impl::read_schema(int address, int quantity,
                                              std::array<std::uint8_t, kMaxAduSize>& reply,
                                              std::size_t& reply_pdu) {
    if (!config.schemas || address + quantity > schema_reg::kEnd)
        return modbus_exception::kIllegalDataAddress;
    const std::shared_ptr<const PacketSchema> schema = config.schemas->current();
    reply[kMbapSize + 1] = static_cast<std::uint8_t>(2 * quantity);
    for (int i = 0; i < quantity; ++i) {
        const auto index = static_cast<std::size_t>(address - schema_reg::kBase + i);
        store_be<std::uint16_t>(&reply[kMbapSize + 2 + 2 * i], schema ? schema->schema_register(index) : 0);
    }
    reply_pdu = 2 + 2 * static_cast<std::size_t>(quantity);
    return 0;
}

std::uint8_t ControlServer::Impl::write_single(std::span<const std::uint8_t> pdu,
                                              std::array<std::uint8_t, kMaxAduSize>& reply, std::size_t& reply_pdu) {
    if (pdu.size() != 5) return modbus_exception::kIllegalDataValue;
    const std::uint16_t value = load_be<std::uint16_t>(&pdu[3]);
    const std::uint8_t exception = write_registers(load_be<std::uint16_t>(&pdu[1]), std::span(&value, 1));
    std::memcpy(&reply[kMbapSize + 1], &pdu[1], 4);  // echo address and value
    reply_pdu = 5;
    return exception;
}

std::uint8_t ControlServer::Impl::write_multiple(std::span<const std::uint8_t> pdu,
                                                std::array<std::uint8_t, kMaxAduSize>& reply,
                                                std::size_t& reply_pdu) {
    const int quantity = pdu.size() >= 6 ? load_be<std::uint16_t>(&pdu[3]) : 0;
    if (pdu.size() < 6 || quantity < 1 || quantity > 123 || pdu[5] != 2 * quantity ||
        pdu.size() != 6 + static_cast<std::size_t>(2 * quantity))
        return modbus_exception::kIllegalDataValue;
    std::array<std::uint16_t, 123> values;
    for (int i = 0; i < quantity; ++i) values[i] = load_be<std::uint16_t>(&pdu[6 + 2 * static_cast<std::size_t>(i)]);
    const std::uint8_t exception = write_registers(load_be<std::uint16_t>(&pdu[1]),
                                                   std::span(values.data(), static_cast<std::size_t>(quantity)));
    std::memcpy(&reply[kMbapSize + 1], &pdu[1], 4);  // echo address and quantity
    reply_pdu = 5;
    return exception;
}

std::size_t ControlServer::Impl::answer_frame(std::span<const std::uint8_t> frame,
                                              std::array<std::uint8_t, kMaxAduSize>& reply) {
    const std::span<const std::uint8_t> pdu = frame.subspan(kMbapSize);
    const std::uint8_t function = pdu[0];

    std::memcpy(reply.data(), frame.data(), kMbapSize);  // same transaction id, protocol 0, unit id
    std::size_t reply_pdu = 0;
    std::uint8_t exception = 0;
    switch (function) {
        case 0x03:  // read holding registers
        case 0x04:  // read input registers
            exception = read_registers(function, pdu, reply, reply_pdu);
            break;
        case 0x06:  // write single register
            exception = write_single(pdu, reply, reply_pdu);
            break;
        case 0x10:  // write multiple registers
            exception = write_multiple(pdu, reply, reply_pdu);
            break;
        default:
            exception = modbus_exception::kIllegalFunction;
    }

    if (exception) {
        reply[kMbapSize] = static_cast<std::uint8_t>(function | 0x80);
        reply[kMbapSize + 1] = exception;
        reply_pdu = 2;
    } else {
        reply[kMbapSize] = function;
    }
    store_be<std::uint16_t>(&reply[4], static_cast<std::uint16_t>(1 + reply_pdu));
    {
        std::lock_guard lock(mu);
        ++stats_.requests;
        if (exception) ++stats_.exceptions;
    }
    return kMbapSize + reply_pdu;
}

void ControlServer::Impl::fill_input(std::array<std::uint16_t, status_reg::kCount>& input) {
    input.fill(0);
    std::lock_guard lock(mu);
    input[status_reg::kMapVersion] =
        config.schemas ? status_reg::kMapVersionSchema : status_reg::kMapVersionValue;
    input[status_reg::kUnitId] = config.unit_id;
    input[status_reg::kRunning] = status.running ? 1 : 0;
    input[status_reg::kFrameState] = static_cast<std::uint16_t>(status.frame_state);
    put_u32(&input[status_reg::kSessionId], status.session_id);
    put_u32(&input[status_reg::kFramesTracked], status.frames_tracked);
    put_u32(&input[status_reg::kFramesDropped], status.frames_dropped);
    put_f32(&input[status_reg::kFps], status.fps);
    put_f32(&input[status_reg::kLatencyP50], status.latency_p50_ms);
    put_f32(&input[status_reg::kLatencyP99], status.latency_p99_ms);
    put_f32(&input[status_reg::kLastResidual], status.last_residual);
    put_u32(&input[status_reg::kFreeDiskMib], status.free_disk_bytes >> 20);
    input[status_reg::kTakeKind] = status.take_kind;
    input[status_reg::kModelState] = status.no_model ? status_reg::kModelStateNone : status_reg::kModelStateReady;
    input[status_reg::kModelCount] = static_cast<std::uint16_t>(models.size());
    input[status_reg::kActiveModel] =
        status.active_model < 0 ? 0xFFFF : static_cast<std::uint16_t>(std::min(status.active_model, 0xFFFE));
    for (std::size_t i = 0; i < models.size(); ++i)
        put_text(&input[status_reg::kModelNames + status_reg::kModelNameRegisters * i],
                 status_reg::kModelNameRegisters, models[i]);
}

// Applies one write request atomically with respect to validation: every register must be writable and every
// value valid before anything happens. Then model selection, metadata and the command run in that order.
std::uint8_t ControlServer::Impl::write_registers(int address, std::span<const std::uint16_t> values) {
    using namespace control_reg;
    const int end = address + static_cast<int>(values.size());
    for (int a = address; a < end; ++a) {
        const bool writable = a == kCommand || a == kSelectModel || (a >= kScene && a < kCount);
        if (!writable) return modbus_exception::kIllegalDataAddress;
    }
    auto staged = holding;
    std::copy(values.begin(), values.end(), staged.begin() + address);
    auto covers = [&](int a) { return address <= a && a < end; };
    const bool select = covers(kSelectModel), command = covers(kCommand);
    const bool text = end > kScene;
    std::size_t model_count;
    {
        std::lock_guard lock(mu);
        model_count = models.size();
    }
    if (select && staged[kSelectModel] >= model_count) return modbus_exception::kIllegalDataValue;
    if (command && staged[kCommand] != kCommandStart && staged[kCommand] != kCommandStop &&
        staged[kCommand] != kCommandTrainingStart)
        return modbus_exception::kIllegalDataValue;

    if (select) {
        if (!handler.on_select_model(staged[kSelectModel])) return modbus_exception::kServerDeviceFailure;
        holding[kSelectModel] = staged[kSelectModel];
    }
    if (text) {
        if (!handler.on_metadata(get_text(&staged[kScene], kTextRegisters),
                                 get_text(&staged[kTake], kTextRegisters),
                                 get_text(&staged[kActor], kTextRegisters)))
            return modbus_exception::kServerDeviceFailure;
        std::copy(staged.begin() + kScene, staged.end(), holding.begin() + kScene);
    }
    if (command) {
        const bool accepted = staged[kCommand] == kCommandStart   ? handler.on_start()
                              : staged[kCommand] == kCommandStop ? handler.on_stop()
                                                                 : handler.on_start_training();
        if (!accepted) return modbus_exception::kServerDeviceFailure;
        holding[kCommand] = staged[kCommand];
    }
    return 0;
}

// ---- public ----

AllowList::AllowList(const std::vector<std::string>& entries) {
    for (const std::string& entry : entries) {
        const std::size_t slash = entry.find('/');
        const std::string ip = entry.substr(0, slash);
        int prefix = 32;
        if (slash != std::string::npos) {
            const std::string bits = entry.substr(slash + 1);
            const bool digits = !bits.empty() && bits.size() <= 2 &&
                                std::all_of(bits.begin(), bits.end(), [](char ch) { return ch >= '0' && ch <= '9'; });
            prefix = digits ? std::stoi(bits) : -1;
            if (prefix < 0 || prefix > 32)
                throw std::invalid_argument("control server: allow_list entry '" + entry +
                                            "': the prefix length must be 0..32");
        }
        in_addr address{};
        if (inet_pton(AF_INET, ip.c_str(), &address) != 1)
            throw std::invalid_argument("control server: allow_list entry '" + entry +
                                        "' is not an IPv4 address or ADDRESS/PREFIX network");
        Net n;
        n.mask = prefix == 0 ? 0u : ~std::uint32_t{0} << (32 - prefix);
        n.network = ntohl(address.s_addr) & n.mask;
        nets_.push_back(n);
    }
}

bool AllowList::admits(std::uint32_t address) const {
    return nets_.empty() ||
           std::any_of(nets_.begin(), nets_.end(), [&](const Net& n) { return (address & n.mask) == n.network; });
}

bool AllowList::admits_everyone() const {
    return nets_.empty() || std::any_of(nets_.begin(), nets_.end(), [](const Net& n) { return n.mask == 0; });
}

ControlServer::ControlServer(ControlServerConfig config, ControlHandler& handler)
    : impl_(std::make_unique<Impl>(std::move(config), handler)) {
    const auto& c = impl_->config;
    if (c.port < 0 || c.port > 65535)
        throw std::invalid_argument("control server: port " + std::to_string(c.port) + " is not 0..65535");
    if (c.max_clients < 1) throw std::invalid_argument("control server: max_clients must be at least 1");
    if (c.frame_timeout.count() <= 0 || c.idle_timeout.count() <= 0)
        throw std::invalid_argument("control server: frame_timeout and idle_timeout must be positive");
    impl_->allowed = AllowList(c.allow_list);
    impl_->holding[control_reg::kSelectModel] = 0xFFFF;
    impl_->listen_or_throw();
    impl_->thread = std::thread([impl = impl_.get()] { impl->run(); });
}

ControlServer::~ControlServer() {
    stop();
}

int ControlServer::port() const {
    return impl_->bound_port;
}

void ControlServer::update_status(const StatusSnapshot& status) {
    std::lock_guard lock(impl_->mu);
    impl_->status = status;
}

void ControlServer::set_models(std::vector<std::string> names) {
    if (names.size() > static_cast<std::size_t>(status_reg::kMaxModels))
        throw std::invalid_argument("control server: " + std::to_string(names.size()) + " models, at most " +
                                    std::to_string(status_reg::kMaxModels) + " can be offered");
    for (std::string& name : names)
        name.resize(std::min<std::size_t>(name.size(), 2 * status_reg::kModelNameRegisters));
    std::lock_guard lock(impl_->mu);
    impl_->models = std::move(names);
}

ControlServerStats ControlServer::stats() const {
    std::lock_guard lock(impl_->mu);
    return impl_->stats_;
}

void ControlServer::stop() {
    std::lock_guard stop_lock(impl_->stop_mu);
    if (impl_->thread.joinable()) {
        const char byte = 1;
        [[maybe_unused]] const auto n = ::write(impl_->wake_write, &byte, 1);
        impl_->thread.join();
    }
    for (int* fd : {&impl_->listen_fd, &impl_->wake_read, &impl_->wake_write}) {
        if (*fd >= 0) ::close(*fd);
        *fd = -1;
    }
}

}  // namespace facecap::downstream
