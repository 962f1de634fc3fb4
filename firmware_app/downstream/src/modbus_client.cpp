// Modbus TCP and RTU clients (libmodbus): one FC16 write of the packet image per send (70 registers for
// version 1, up to 123 for version 2).
#include "facecap/downstream/modbus_client.hpp"

#include <modbus.h>

#include <algorithm>
#include <cerrno>
#include <stdexcept>

#include "facecap/downstream/packet.hpp"
#include "facecap/downstream/schema.hpp"

namespace facecap::downstream {

namespace {

constexpr int kMaxWriteRegisters = 123;  // one FC16 request (Modbus application protocol, 6.12)

bool is_modbus_exception(int error_number) {
    return error_number >= EMBXILFUN && error_number <= EMBXGTAR;
}

void check(bool ok, const std::string& what) {
    if (!ok) throw std::invalid_argument(what);
}

void check_common(int base_register, std::chrono::milliseconds response_timeout, const std::string& kind) {
    check(base_register >= 0 && base_register + static_cast<int>(kPacketRegisters) <= 65536,
          kind + ": base_register " + std::to_string(base_register) + " leaves no room for " +
              std::to_string(kPacketRegisters) + " registers (0.." +
              std::to_string(65536 - kPacketRegisters) + ")");
    check(response_timeout.count() > 0 && response_timeout.count() < 60000,
          kind + ": response_timeout must be 1..59999 ms, not " + std::to_string(response_timeout.count()));
}

}  // namespace

std::chrono::microseconds rtu_transaction_time(int baud, char parity, int data_bits, int stop_bits,
                                               int registers) {
    if (baud <= 0) throw std::invalid_argument("rtu_transaction_time: baud must be positive");
    const double bits_per_char = 1 + data_bits + (parity == 'N' ? 0 : 1) + stop_bits;
    const double char_us = bits_per_char * 1e6 / baud;
    // Modbus over serial line: 3.5 characters of silence end a frame; above 19200 baud a fixed 1750 us.
    const double silence_us = baud > 19200 ? 1750.0 : 3.5 * char_us;
    const double request_chars =
        9 + 2.0 * registers;          // address, function, start, count, byte count, data, CRC
    const double response_chars = 8;  // address, function, start, count, CRC
    return std::chrono::microseconds(
        static_cast<long long>((request_chars + response_chars) * char_us + 2 * silence_us + 0.5));
}

double rtu_recommended_rate_hz(int baud, char parity, int data_bits, int stop_bits) {
    const auto t =
        rtu_transaction_time(baud, parity, data_bits, stop_bits, static_cast<int>(kPacketRegisters));
    return 0.5 * 1e6 / static_cast<double>(t.count());
}

// ---- common ----

ModbusClientBase::ModbusClientBase(int unit_id, int base_register, std::chrono::milliseconds response_timeout)
    : unit_id_(unit_id),
      base_register_(base_register),
      response_timeout_(response_timeout),
      registers_(kMaxPacketSize / 2) {}

ModbusClientBase::~ModbusClientBase() {
    ModbusClientBase::disconnect();
}

void ModbusClientBase::disconnect() {
    if (ctx_) {
        modbus_close(ctx_);
        modbus_free(ctx_);
        ctx_ = nullptr;
    }
    connected_ = false;
}

bool ModbusClientBase::open(modbus_t* ctx, const std::string& what) {
    disconnect();
    if (!ctx) {
        last_error_ = what + ": cannot create a libmodbus context: " + modbus_strerror(errno);
        return false;
    }
    ctx_ = ctx;
    const auto ms = response_timeout_.count();
    const auto sec = static_cast<std::uint32_t>(ms / 1000),
               usec = static_cast<std::uint32_t>((ms % 1000) * 1000);
    if (modbus_set_slave(ctx_, unit_id_) == -1 || modbus_set_response_timeout(ctx_, sec, usec) == -1 ||
        modbus_set_byte_timeout(ctx_, sec, usec) == -1) {
        last_error_ = what + ": " + modbus_strerror(errno);
        disconnect();
        return false;
    }
    if (modbus_connect(ctx_) == -1) {
        last_error_ = what + ": connect failed: " + modbus_strerror(errno);
        disconnect();
        return false;
    }
    connected_ = true;
    return true;
}

bool ModbusClientBase::send(const std::vector<std::uint8_t>& bytes) {
    if (!connected_) {
        last_error_ = name() + ": not connected";
        return false;
    }
    // Version 1 (70 registers) or 2 (its length / 2, at most 182): FC16 writes of at most 123 registers,
    // in order, so the CRC lands last.
    const int n = static_cast<int>(bytes.size() / 2);
    if (!is_packet_image(bytes) || base_register_ + n > 65536) {
        last_error_ = name() + ": packet image of " + std::to_string(bytes.size()) + " bytes at register " +
                      std::to_string(base_register_);
        return false;
    }
    for (std::size_t i = 0; i < static_cast<std::size_t>(n); ++i)
        registers_[i] = static_cast<std::uint16_t>((bytes[2 * i] << 8) | bytes[2 * i + 1]);
    int done = 0;
    while (done < n) {
        const int part = std::min(n - done, kMaxWriteRegisters);
        if (modbus_write_registers(ctx_, base_register_ + done, part, registers_.data() + done) != part)
            break;
        done += part;
    }
    if (done == n) return true;
    const int error_number = errno;
    last_error_ = name() + ": write failed: " + modbus_strerror(error_number);
    if (!link_survives(error_number)) disconnect();
    return false;
}

// ---- TCP ----

ModbusTcpClient::ModbusTcpClient(ModbusTcpConfig config)
    : ModbusClientBase(config.unit_id, config.base_register, config.response_timeout),
      config_(std::move(config)) {
    check(!config_.host.empty(), "modbus-tcp: host is empty");
    check(config_.port > 0 && config_.port <= 65535,
          "modbus-tcp: port " + std::to_string(config_.port) + " is not 1..65535");
    check(config_.unit_id >= 0 && config_.unit_id <= 255,
          "modbus-tcp: unit_id " + std::to_string(config_.unit_id) + " is not 0..255");
    check_common(config_.base_register, config_.response_timeout, "modbus-tcp");
}

std::string ModbusTcpClient::name() const {
    return "modbus-tcp " + config_.host + ":" + std::to_string(config_.port);
}

bool ModbusTcpClient::connect() {
    const std::string port = std::to_string(config_.port);
    return open(modbus_new_tcp_pi(config_.host.c_str(), port.c_str()), name());
}

// A server exception leaves the connection usable; anything else (timeout, reset, garbled reply) may leave
// a late response in the stream, so the connection is reopened.
bool ModbusTcpClient::link_survives(int error_number) const {
    return is_modbus_exception(error_number);
}

// ---- RTU ----

ModbusRtuClient::ModbusRtuClient(ModbusRtuConfig config)
    : ModbusClientBase(config.unit_id, config.base_register, config.response_timeout),
      config_(std::move(config)) {
    check(!config_.device.empty(), "modbus-rtu: device is empty");
    check(config_.baud > 0, "modbus-rtu: baud " + std::to_string(config_.baud) + " is not positive");
    check(config_.parity == 'N' || config_.parity == 'E' || config_.parity == 'O',
          std::string("modbus-rtu: parity '") + config_.parity + "' is not N, E or O");
    check(config_.data_bits >= 5 && config_.data_bits <= 8,
          "modbus-rtu: data_bits " + std::to_string(config_.data_bits) + " is not 5..8");
    check(config_.stop_bits == 1 || config_.stop_bits == 2,
          "modbus-rtu: stop_bits " + std::to_string(config_.stop_bits) + " is not 1 or 2");
    check(config_.unit_id >= 1 && config_.unit_id <= 247,
          "modbus-rtu: unit_id " + std::to_string(config_.unit_id) + " is not 1..247");
    check_common(config_.base_register, config_.response_timeout, "modbus-rtu");
}

std::string ModbusRtuClient::name() const {
    return "modbus-rtu " + config_.device + "@" + std::to_string(config_.baud);
}

bool ModbusRtuClient::connect() {
    if (!open(modbus_new_rtu(config_.device.c_str(), config_.baud, config_.parity, config_.data_bits,
                             config_.stop_bits),
              name()))
        return false;
    if (config_.rs485 && modbus_rtu_set_serial_mode(ctx_, MODBUS_RTU_RS485) == -1) {
        last_error_ = name() + ": cannot switch to RS-485 mode: " + modbus_strerror(errno);
        disconnect();
        return false;
    }
    return true;
}

// On a serial line a timeout or a garbled reply is noise or a silent peer, not a broken link: flush and go
// on. I/O errors (adapter unplugged) reopen the device.
bool ModbusRtuClient::link_survives(int error_number) const {
    if (is_modbus_exception(error_number)) return true;
    if (error_number == ETIMEDOUT || error_number == EMBBADCRC || error_number == EMBBADDATA ||
        error_number == EMBBADSLAVE || error_number == EMBMDATA) {
        modbus_flush(ctx_);
        return true;
    }
    return false;
}

}  // namespace facecap::downstream
