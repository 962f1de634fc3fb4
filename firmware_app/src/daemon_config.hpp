// facecapd's configuration: the command line and the validated board file turned, once, into a typed
// DaemonConfig. Nothing after resolve_config() looks a board key up by its name.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "facecap/board/config.hpp"
#include "facecap/downstream/control_server.hpp"
#include "facecap/downstream/modbus_client.hpp"
#include "facecap/downstream/udp_sender.hpp"
#include "facecap/hal/gpio.hpp"
#include "facecap/timecode.hpp"
#include "tracking_stage.hpp"

namespace facecap::daemon {

// The command line (main.cpp parses it with CLI11).
struct DaemonArgs {
    std::filesystem::path board_file;
    std::vector<std::string> overrides;             // --set KEY=VALUE
    std::optional<std::filesystem::path> sessions;  // --sessions DIR (else sessions.dir)
    bool check_config = false;
    bool offline = false;  // --check-config --offline: the files only, no device opened
    bool virtual_time = false;  // the sim devices run on a virtual clock (tests): no frame is ever dropped
    std::optional<std::string> init;  // --init: tracker start of each take (else tracker.init)
    std::optional<std::uint64_t> min_free_mib;  // --min-free-mib (else sessions.min_free_mib)
    std::size_t frame_queue = 16;     // frames waiting for the tracker before the oldest is dropped
    bool list_sessions = false;       // --list-sessions: print the takes and exit
    std::optional<std::string> mark_fetched;  // --mark-fetched ID: the host has a copy of take ID
};

// A configuration problem; what() names the file, the key and the problem.
class ConfigError : public std::runtime_error {
  public:
    using std::runtime_error::runtime_error;
};

// The downstream transports enabled on the board (each runs on its own sender thread).
struct TransportsConfig {
    std::optional<downstream::ModbusTcpConfig> modbus_tcp;  // downstream.modbus.*
    std::optional<downstream::ModbusRtuConfig> modbus_rtu;  // downstream.rtu.*
    double rtu_rate_hz = 25;                                // downstream.rtu.rate_hz
    std::optional<downstream::UdpConfig> udp;               // downstream.udp.*
    int packet_version = 2;                                 // downstream.packet_version: 1 or 2
};

// The board file and command line turned into what the daemon needs.
struct DaemonConfig {
    board::BoardConfig board;  // for the board factory (camera and GPIO); the daemon reads the fields below
    std::string board_name;    // the board file's stem (manifest `board`)
    std::string camera_backend, gpio_backend;
    std::map<std::string, std::string> camera_keys;  // camera.* without the prefix (manifest `camera`)
    std::filesystem::path sessions_root;
    std::filesystem::path model_path;
    std::string unit;           // unit.id as in the board file
    std::string session_unit;   // unit.id made a valid session unit name ([A-Za-z0-9_], '-' -> '_')
    std::uint16_t unit_id = 0;  // packets and status registers: the number unit.id ends with, else 0
    TrackingOptions tracking;
    TimecodeRate timecode_rate;           // timecode.rate (auto resolved from camera.fps)
    std::int64_t timecode_offset_ns = 0;  // timecode.offset_ms
    std::string timecode_note;            // how an `auto` rate was chosen ("" when given)
    std::string record_frames = "none";
    std::uint64_t min_free_mib = 64;          // a take needs this much free disk space
    std::uint64_t keep_free_mib = 0;          // sessions.keep_free_mib: retention goal, 0 = off
    bool prune_unfetched = false;             // sessions.prune_unfetched
    std::filesystem::path models_dir;         // models.dir: <actor>.fcm bundles offered for selection
    std::int64_t long_press_ns = 2'000'000'000;  // gpio.button.long_press_ms
    bool sim_camera = false, sim_gpio = false;
    bool virtual_time = false;   // --virtual-time
    std::size_t frame_queue = 16;  // --frame-queue
    bool finite_source = false;  // a non-looping sim camera: its end of stream ends a host-sim run
    bool replay = false;         // asfast sim or virtual time: lossless queue, latency from arrival
    std::vector<hal::ScriptedPress> script;
    std::optional<std::filesystem::path> points_dir;  // ground truth <camera.sim.path>/../points
    std::optional<std::filesystem::path> control_socket;      // gpio.sim.socket
    TransportsConfig transports;
    std::optional<downstream::ControlServerConfig> control;  // control.modbus.* when enabled
    // Every take's manifest maps for `facecap replay` (SessionInfo::sections): `board_config` (every key with a
    // value, defaults included, after --set), `tracker` (tracking_manifest of `tracking`, --init applied) and
    // `calibration` (the resolved intrinsics and distortion when calibration.enabled).
    std::vector<std::pair<std::string, ManifestValues>> manifest_sections;
};

// Loads and validates the board file with the overrides. Throws ConfigError (board errors keep their
// "<file>: <key>: <problem>" text).
DaemonConfig resolve_config(const DaemonArgs& args);

// "host-sim" -> "host_sim"; empty or too long names are cut/filled so the session library accepts them.
std::string session_unit_name(const std::string& unit_id);
// The number a unit id ends with ("rpi4-3" -> 3), or 0; clamped to 65535.
std::uint16_t numeric_unit_id(const std::string& unit_id);

}  // namespace facecap::daemon
