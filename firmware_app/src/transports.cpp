#include "transports.hpp"

#include "facecap/downstream/modbus_client.hpp"
#include "facecap/downstream/udp_sender.hpp"

namespace facecap::daemon {

void Transports::stop() {
    for (auto& s : senders) s->stop();
}

Transports make_transports(const DaemonConfig& config) {
    const TransportsConfig& t = config.transports;
    Transports out;
    if (t.packet_version == 2) out.schemas = std::make_shared<downstream::SchemaRegistry>();
    downstream::SenderConfig unpaced;
    if (config.replay) unpaced.full_wait = std::chrono::milliseconds(1000);
    auto add = [&out](const char* name, std::unique_ptr<downstream::Transport> transport,
                      const downstream::SenderConfig& sc) {
        out.senders.push_back(std::make_unique<downstream::SenderThread>(std::move(transport), sc));
        out.refs.push_back({name, out.senders.back().get()});
    };
    if (t.modbus_tcp) add("modbus_tcp", std::make_unique<downstream::ModbusTcpClient>(*t.modbus_tcp), unpaced);
    if (t.modbus_rtu) {
        downstream::SenderConfig sc;
        sc.max_rate_hz = t.rtu_rate_hz;
        add("modbus_rtu", std::make_unique<downstream::ModbusRtuClient>(*t.modbus_rtu), sc);
    }
    if (t.udp) add("udp", std::make_unique<downstream::UdpSender>(*t.udp, out.schemas), unpaced);
    return out;
}

}  // namespace facecap::daemon
