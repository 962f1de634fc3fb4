// Modbus clients: write each packet image into a downstream server's holding registers (FC16), TCP or RTU.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

#include "facecap/downstream/transport.hpp"

// libmodbus's context, kept out of this header.
typedef struct _modbus modbus_t;  // NOLINT(modernize-use-using): must match <modbus.h>

namespace facecap::downstream {

struct ModbusTcpConfig {
    std::string host = "127.0.0.1";  // IPv4 address of the downstream server
    int port = 502;
    int unit_id = 1;        // Modbus unit identifier (slave address) put in each request
    int base_register = 0;  // holding register receiving the packet's register 0 (70 registers from here)
    // Bounds both the TCP connect and the wait for each write's response.
    std::chrono::milliseconds response_timeout{500};
};

struct ModbusRtuConfig {
    std::string device;  // e.g. /dev/ttyAMA0 or an RS-485 adapter
    int baud = 115200;
    char parity = 'N';  // 'N', 'E' or 'O'
    int data_bits = 8;
    int stop_bits = 1;
    int unit_id = 1;  // slave address 1..247
    int base_register = 0;
    bool rs485 = false;  // switch the UART to RS-485 mode (TIOCSRS485) when opening
    std::chrono::milliseconds response_timeout{100};
};

// Wire time of one RTU packet write: FC16 request (9 + 2 * registers bytes) and response (8 bytes), each
// followed by the 3.5-character silent interval, at the character size given by the line settings
// (start bit + data bits + parity bit if any + stop bits).
std::chrono::microseconds rtu_transaction_time(int baud, char parity = 'N', int data_bits = 8,
                                               int stop_bits = 1, int registers = 70);
// The rate rule's default: half the line's capacity (headroom for the server's turnaround), in packets/s.
double rtu_recommended_rate_hz(int baud, char parity = 'N', int data_bits = 8, int stop_bits = 1);

// Shared by the TCP and RTU clients: one libmodbus context, FC16 writes.
class ModbusClientBase : public Transport {
  public:
    ~ModbusClientBase() override;
    void disconnect() override;
    bool connected() const override { return connected_; }
    bool send(const std::vector<std::uint8_t>& bytes) override;
    std::string last_error() const override { return last_error_; }

  protected:
    ModbusClientBase(int unit_id, int base_register, std::chrono::milliseconds response_timeout);
    // Opens ctx (already created by the subclass) and applies unit id and timeouts.
    bool open(modbus_t* ctx, const std::string& what);
    // After a failed write: true keeps the link (peer answered with an exception, or an RTU timeout).
    virtual bool link_survives(int error_number) const = 0;

    modbus_t* ctx_ = nullptr;
    bool connected_ = false;
    std::string last_error_;
    const int unit_id_;
    const int base_register_;
    const std::chrono::milliseconds response_timeout_;
    std::vector<std::uint16_t> registers_;
};

class ModbusTcpClient final : public ModbusClientBase {
  public:
    // Checks the configuration (throws std::invalid_argument naming the bad setting); connects later.
    explicit ModbusTcpClient(ModbusTcpConfig config);
    std::string name() const override;
    bool connect() override;

  private:
    bool link_survives(int error_number) const override;
    const ModbusTcpConfig config_;
};

class ModbusRtuClient final : public ModbusClientBase {
  public:
    explicit ModbusRtuClient(ModbusRtuConfig config);
    std::string name() const override;
    bool connect() override;

  private:
    bool link_survives(int error_number) const override;
    const ModbusRtuConfig config_;
};

}  // namespace facecap::downstream
