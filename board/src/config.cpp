// Board files: the key table, typed values, reading the YAML tree (yaml_reader.cpp) and validation.
#include "facecap/board/config.hpp"

#include "camera_controls.hpp"

#include <arpa/inet.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "yaml_reader.hpp"

namespace facecap::board {
namespace {

using T = KeyType;

KeySpec req(std::string_view key, T type, std::string_view help) {
    KeySpec s;
    s.key = key;
    s.type = type;
    s.required = true;
    s.help = help;
    return s;
}
KeySpec opt(std::string_view key, T type, std::string_view help) {
    KeySpec s;
    s.key = key;
    s.type = type;
    s.help = help;
    return s;
}
KeySpec def(std::string_view key, T type, std::string_view value, std::string_view help) {
    KeySpec s;
    s.key = key;
    s.type = type;
    s.default_value = value;
    s.has_default = true;
    s.help = help;
    return s;
}
KeySpec range(KeySpec s, double lo, double hi) {
    s.min = lo;
    s.max = hi;
    return s;
}
KeySpec choices(KeySpec s, std::vector<std::string_view> c) {
    s.choices = std::move(c);
    return s;
}
KeySpec list(KeySpec s, std::size_t lo, std::size_t hi) {
    s.list_min = lo;
    s.list_max = hi;
    return s;
}

std::vector<KeySpec> make_table() {
    return {
        def("unit.id", T::string, "facecap-0", "name of this capture unit in packets and manifests"),
        choices(req("camera.backend", T::choice, "camera backend"), {"libcamera", "v4l2", "sim"}),
        def("camera.device", T::string, "",
            "v4l2: /dev/videoN; libcamera: camera id or index (empty = first)"),
        range(req("camera.width", T::integer, "frame width in pixels"), 16, 8192),
        range(req("camera.height", T::integer, "frame height in pixels"), 16, 8192),
        range(req("camera.fps", T::number, "frame rate"), 0.1, 1000),
        choices(def("camera.pixel_format", T::choice, "auto", "capture format (all become 8-bit luma)"),
                {"auto", "grey", "y10", "y10p", "yuyv", "nv12", "yuv420", "mjpeg"}),
        range(def("camera.buffers", T::integer, "4", "capture buffers in flight"), 2, 32),
        def("camera.auto_exposure", T::boolean, "true", "libcamera/v4l2: automatic exposure and gain"),
        range(opt("camera.exposure_us", T::integer, "libcamera/v4l2: manual exposure time in microseconds"),
              1, 10'000'000),
        range(opt("camera.analogue_gain", T::number, "libcamera/v4l2: manual analogue gain (1 = none)"), 1,
              64),
        list(range(opt("camera.frame_duration_us", T::numbers,
                       "libcamera/v4l2: frame-duration limits [min, max] in microseconds (default 1/fps)"),
                   100, 10'000'000),
             2, 2),
        def("camera.hflip", T::boolean, "false", "libcamera/v4l2: mirror the image left-right"),
        def("camera.vflip", T::boolean, "false", "libcamera/v4l2: flip the image upside down"),
        choices(def("camera.rotation", T::integer, "0", "libcamera/v4l2: rotate the image (degrees)"),
                {"0", "180"}),
        opt("camera.sensor_mode", T::string, "libcamera: sensor output WxH or WxH:BITS (e.g. 2028x1520:12)"),
        range(def("camera.frame_step", T::integer, "1",
                  "libcamera: keep one frame in N (the virtual camera shows each image 4 times)"),
              1, 64),
        def("camera.paced", T::boolean, "false",
            "libcamera: queue requests at camera.fps x camera.frame_step (a camera without frame timing of "
            "its "
            "own, such as the virtual camera)"),
        range(def("camera.max_frames", T::integer, "0",
                  "libcamera: end of stream after N kept frames (0: endless; for test sources)"),
              0, 1'000'000'000),
        opt("camera.sim.path", T::path, "sim: directory of JPEG/PGM/PPM frames, a .y4m file or one image"),
        choices(def("camera.sim.source", T::choice, "path",
                    "sim: frames from camera.sim.path or a synthetic renderer"),
                {"path", "synthetic"}),
        def("camera.sim.loop", T::boolean, "false", "sim: start again after the last frame"),
        choices(def("camera.sim.pacing", T::choice, "clock",
                    "sim: at camera.fps on the clock, or as fast as consumed"),
                {"clock", "asfast"}),
        choices(req("gpio.backend", T::choice, "GPIO backend"), {"gpiod", "sim"}),
        def("gpio.chip", T::string, "gpiochip0", "gpiod: chip name, path, label or number"),
        range(opt("gpio.chip_lines", T::integer, "gpiod: lines on the chip, to check pin numbers at load"), 1,
              1024),
        range(opt("gpio.button.line", T::integer, "gpiod: button line offset (BCM GPIO number on a Pi)"), 0,
              1023),
        def("gpio.button.active_low", T::boolean, "true", "the button pulls the line low when pressed"),
        choices(def("gpio.button.bias", T::choice, "pull-up", "bias on the button line"),
                {"pull-up", "pull-down", "disabled", "as-is"}),
        range(def("gpio.button.debounce_ms", T::integer, "30", "debounce window"), 0, 1000),
        range(def("gpio.button.long_press_ms", T::integer, "2000",
                  "a press held this long while idle starts a training take"),
              200, 30000),
        range(opt("gpio.led.line", T::integer, "gpiod: status LED line offset (absent: no LED)"), 0, 1023),
        def("gpio.led.active_low", T::boolean, "false", "the LED lights when the line is low"),
        def("gpio.sim.script", T::string, "", "sim: timeline, e.g. 'start@frame:0, stop@end'"),
        opt("gpio.sim.socket", T::path, "sim: control socket path (press, status)"),
        def("calibration.enabled", T::boolean, "false", "undistort frames with the calibration below"),
        opt("calibration.file", T::path,
            "an OpenCV calibration YAML (camera_matrix, distortion_coefficients)"),
        choices(def("calibration.convention", T::choice, "opencv",
                    "pixel origin of cc: opencv (0-based) or bouguet (Matlab, 1-based)"),
                {"opencv", "bouguet"}),
        range(opt("calibration.width", T::integer, "image width the calibration was made at"), 16, 8192),
        range(opt("calibration.height", T::integer, "image height the calibration was made at"), 16, 8192),
        list(opt("calibration.fc", T::numbers, "focal lengths [fx, fy] in pixels"), 2, 2),
        list(opt("calibration.cc", T::numbers, "principal point [cx, cy] in pixels"), 2, 2),
        range(def("calibration.alpha_c", T::number, "0", "skew coefficient"), -1, 1),
        list(opt("calibration.kc", T::numbers,
                 "distortion [k1, k2, p1, p2, k3] (missing trailing terms are 0)"),
             1, 5),
        req("model.path", T::path, "trained model bundle (.fcm) used at start-up"),
        def("models.dir", T::path, "/var/lib/facecap/models",
            "folder of <actor>.fcm bundles offered for selection (Modbus, control socket)"),
        choices(
            def("downstream.packet_version", T::integer, "2",
                "packet layout: 2 (schema-described, timecode; docs/protocol.md) or 1 (the 140-byte packet)"),
            {"1", "2"}),
        def("downstream.modbus.enabled", T::boolean, "false", "write packets to a Modbus TCP server"),
        opt("downstream.modbus.host", T::string, "Modbus TCP server address"),
        range(def("downstream.modbus.port", T::integer, "502", "Modbus TCP server port"), 1, 65535),
        range(def("downstream.modbus.base", T::integer, "0", "first holding register written"), 0, 65535),
        range(def("downstream.modbus.unit_id", T::integer, "1", "Modbus unit id"), 0, 255),
        range(def("downstream.modbus.timeout_ms", T::integer, "100", "response timeout"), 1, 60000),
        def("downstream.rtu.enabled", T::boolean, "false", "write packets over Modbus RTU (RS-485)"),
        opt("downstream.rtu.device", T::path, "serial device, e.g. /dev/ttyAMA1"),
        choices(def("downstream.rtu.baud", T::integer, "115200", "serial baud rate"),
                {"9600", "19200", "38400", "57600", "115200", "230400", "460800", "921600"}),
        choices(def("downstream.rtu.parity", T::choice, "even",
                    "serial parity (8 data bits, 1 stop bit; 2 with none)"),
                {"none", "even", "odd"}),
        range(
            def("downstream.rtu.rate_hz", T::number, "25", "packets per second over RTU (the link is slow)"),
            0.1, 1000),
        def("downstream.udp.enabled", T::boolean, "false", "send packets as UDP datagrams"),
        opt("downstream.udp.host", T::string, "UDP destination address"),
        range(def("downstream.udp.port", T::integer, "9750", "UDP destination port"), 1, 65535),
        choices(def("timecode.rate", T::choice, "auto",
                    "SMPTE timecode rate of frames.csv and the packets (auto: camera.fps when it is one, "
                    "else 25)"),
                {"auto", "24", "25", "30", "50", "60", "29.97", "59.94"}),
        range(def("timecode.offset_ms", T::integer, "0",
                  "added to UTC before the timecode is taken (local time, or a studio's timecode origin)"),
              -86'400'000, 86'400'000),
        def("control.modbus.enabled", T::boolean, "true",
            "Modbus TCP server on the unit for status and start/stop"),
        def("control.modbus.bind", T::string, "127.0.0.1", "IPv4 address the control server listens on"),
        range(def("control.modbus.port", T::integer, "1502", "control server port"), 1, 65535),
        def("control.modbus.allow", T::strings,
            "127.0.0.0/8, 10.0.0.0/8, 172.16.0.0/12, 192.168.0.0/16, 169.254.0.0/16",
            "client networks allowed (IPv4 CIDR): loopback, private and link-local by default; empty: all"),
        def("sessions.dir", T::path, "/var/lib/facecap/sessions", "where session directories are written"),
        range(def("sessions.min_free_mib", T::integer, "64",
                  "free space a take needs, and the training-take guard (MiB)"),
              0, 1048576),
        range(def("sessions.keep_free_mib", T::integer, "0",
                  "retention: remove the oldest fetched takes until this much is free (MiB; 0: never)"),
              0, 1048576),
        def("sessions.prune_unfetched", T::boolean, "false",
            "retention may also remove takes the host has not fetched (data loss: only when asked)"),
        choices(def("record.frames", T::choice, "none", "also record the frames of a session"),
                {"none", "jpeg", "y4m"}),
        range(def("tracker.max_iterations", T::integer, "20",
                  "AAA iterations per frame at most (tracker default)"),
              1, 100),
        def("tracker.init", T::string, "auto", "start of every take: auto, mean or gsa:FILE"),
        choices(def("tracker.warp", T::choice, "auto", "warp kernel"), {"auto", "float", "fixed", "neon"}),
        choices(def("tracker.smoothing", T::choice, "causal", "online smoothing of the parameters"),
                {"none", "causal"}),
        range(opt("tracker.lost_residual", T::number, "residual above which a frame counts as lost"), 0,
              1e12),
        range(def("tracker.au_limit", T::number, "0",
                  "> 0: every AU kept within +-this during each fit (0: no limit, the thesis)"),
              0, 10),
    };
}

std::string trim(std::string_view s) {
    while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
    while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
    return std::string(s);
}

std::string number_text(double v) {
    if (std::floor(v) == v && std::abs(v) < 1e15) return std::to_string(static_cast<long long>(v));
    char buf[40];
    std::snprintf(buf, sizeof buf, "%.17g", v);
    // Shortest form that reads back the same.
    for (int p = 1; p <= 17; ++p) {
        char b[40];
        std::snprintf(b, sizeof b, "%.*g", p, v);
        if (std::strtod(b, nullptr) == v) return b;
    }
    return buf;
}

std::string allowed(const KeySpec& s) {
    if (!s.choices.empty()) {
        std::string c;
        for (auto x : s.choices) c += (c.empty() ? "" : ", ") + std::string(x);
        return "one of " + c;
    }
    switch (s.type) {
        case T::integer:
            return "a whole number in " + number_text(s.min) + ".." + number_text(s.max);
        case T::number:
            return "a number in " + number_text(s.min) + ".." + number_text(s.max);
        case T::boolean:
            return "true or false";
        case T::numbers:
            return s.list_min == s.list_max ? "a list of " + std::to_string(s.list_min) + " numbers"
                                            : "a list of " + std::to_string(s.list_min) + ".." +
                                                  std::to_string(s.list_max) + " numbers";
        case T::strings:
            return "a list of text";
        default:
            return "text";
    }
}

std::optional<double> parse_double(const std::string& t) {
    if (t.empty()) return std::nullopt;
    char* end = nullptr;
    const double v = std::strtod(t.c_str(), &end);
    if (end != t.c_str() + t.size() || !std::isfinite(v)) return std::nullopt;
    return v;
}

// Splits "[a, b]" or "a,b" into trimmed items.
std::vector<std::string> split_list(std::string t) {
    t = trim(t);
    if (t.size() >= 2 && t.front() == '[' && t.back() == ']') t = t.substr(1, t.size() - 2);
    std::vector<std::string> items;
    if (trim(t).empty()) return items;
    std::stringstream ss(t);
    std::string item;
    while (std::getline(ss, item, ',')) items.push_back(trim(item));
    return items;
}

bool valid_ipv4(const std::string& s) {
    in_addr a{};
    return inet_pton(AF_INET, s.c_str(), &a) == 1;
}

bool valid_cidr(const std::string& s) {
    const auto slash = s.find('/');
    if (slash == std::string::npos) return valid_ipv4(s);
    const std::string bits = s.substr(slash + 1);
    if (bits.empty() || bits.size() > 2 || bits.find_first_not_of("0123456789") != std::string::npos)
        return false;
    return valid_ipv4(s.substr(0, slash)) && std::stoi(bits) <= 32;
}

// Parses one value of `spec` from text items (one item for scalars). `where` names the file for errors.
BoardValue parse_value(const KeySpec& s, const std::vector<std::string>& items, bool is_list,
                       const std::string& where, const VariableLookup& lookup,
                       const std::filesystem::path& base_dir, int line = 0) {
    const std::string key(s.key);
    auto error = [&](const std::string& problem) { return BoardError(where, line, key, problem); };
    auto fail = [&](const std::string& got) {
        return error("'" + got + "' is not allowed; expected " + allowed(s));
    };
    std::vector<std::string> expanded;
    for (const auto& item : items) {
        try {
            expanded.push_back(expand_variables(item, lookup));
        } catch (const std::invalid_argument& e) {
            throw error(e.what());
        }
    }
    const bool list_type = s.type == T::numbers || s.type == T::strings;
    if (is_list && !list_type) throw error("a list is not allowed; expected " + allowed(s));
    if (list_type) {
        if (s.type == T::strings) {
            std::vector<std::string> out;
            for (auto& e : expanded) {
                if (key == "control.modbus.allow" && !valid_cidr(e))
                    throw error("'" + e + "' is not an IPv4 address or network (a.b.c.d/n)");
                out.push_back(e);
            }
            return out;
        }
        std::vector<double> out;
        for (auto& e : expanded) {
            auto v = parse_double(e);
            if (!v) throw error("'" + e + "' is not a number; expected " + allowed(s));
            out.push_back(*v);
        }
        if (out.size() < s.list_min || out.size() > s.list_max)
            throw error(std::to_string(out.size()) + " numbers given; expected " + allowed(s));
        return out;
    }
    const std::string& t = expanded.front();
    if (!s.choices.empty()) {
        bool ok = false;
        for (auto c : s.choices) ok = ok || t == c;
        if (!ok) throw fail(t);
    }
    switch (s.type) {
        case T::string:
        case T::choice:
            if (key == "control.modbus.bind" && !valid_ipv4(t))
                throw error("'" + t + "' is not an IPv4 address");
            return t;
        case T::path: {
            if (t.empty()) return t;
            std::filesystem::path p(t);
            if (p.is_relative() && !base_dir.empty()) p = base_dir / p;
            return p.lexically_normal().string();
        }
        case T::integer: {
            auto v = parse_double(t);
            if (!v || std::floor(*v) != *v) throw fail(t);
            if (s.choices.empty() && (*v < s.min || *v > s.max)) throw fail(t);
            return static_cast<std::int64_t>(*v);
        }
        case T::number: {
            auto v = parse_double(t);
            if (!v || *v < s.min || *v > s.max) throw fail(t);
            return *v;
        }
        case T::boolean: {
            std::string l;
            for (char c : t) l += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
            if (l == "true" || l == "yes" || l == "on" || l == "1") return true;
            if (l == "false" || l == "no" || l == "off" || l == "0") return false;
            throw fail(t);
        }
        default:
            break;
    }
    throw fail(t);
}

std::string value_text(const BoardValue& v) {
    return std::visit(
        [](const auto& x) -> std::string {
            using X = std::decay_t<decltype(x)>;
            if constexpr (std::is_same_v<X, std::string>)
                return x;
            else if constexpr (std::is_same_v<X, std::int64_t>)
                return std::to_string(x);
            else if constexpr (std::is_same_v<X, double>)
                return number_text(x);
            else if constexpr (std::is_same_v<X, bool>)
                return x ? "true" : "false";
            else if constexpr (std::is_same_v<X, std::vector<double>>) {
                std::string s = "[";
                for (std::size_t i = 0; i < x.size(); ++i) s += (i ? ", " : "") + number_text(x[i]);
                return s + "]";
            } else {
                std::string s = "[";
                for (std::size_t i = 0; i < x.size(); ++i) s += (i ? ", " : "") + x[i];
                return s + "]";
            }
        },
        v);
}

// The text a scalar gives a key of type `t`: text keys take the scalar as written (`device: 0` is "0"),
// typed keys the value PyYAML resolves (0x1E is 30, 1_000 is 1000, yes is true, ~ is empty).
std::string item_text(const internal::YamlScalar& v, KeyType t) {
    using K = internal::YamlScalar::Kind;
    if (t == T::string || t == T::path || t == T::choice || t == T::strings || v.kind == K::text)
        return v.source;
    switch (v.kind) {
        case K::null:
            return "";
        case K::boolean:
            return v.boolean ? "true" : "false";
        case K::integer:
            return std::to_string(v.integer);
        case K::real:
            return std::isfinite(v.real) ? number_text(v.real) : v.source;
        default:
            return v.source;
    }
}

struct TreeReader {
    std::string where;
    const VariableLookup& lookup;
    std::filesystem::path base_dir;
    BoardConfig& config;
    std::map<std::string, int> lines;  // dotted key -> line it was set at (a.b: and a: {b:} are one key)

    [[noreturn]] void unknown(const std::string& key, const std::string& prefix, int line) const {
        std::vector<std::string> names;
        const std::string parent = prefix.empty() ? "" : prefix + ".";
        for (const auto& k : board_keys()) {
            if (k.key.substr(0, parent.size()) != parent) continue;
            std::string rest(k.key.substr(parent.size()));
            rest = rest.substr(0, rest.find('.'));
            if (std::find(names.begin(), names.end(), rest) == names.end()) names.push_back(rest);
        }
        std::string known;
        for (const auto& n : names) known += " " + n + (&n == &names.back() ? "" : ",");
        throw BoardError(where, line, key,
                         "unknown key (known " +
                             (prefix.empty() ? std::string("sections") : "keys in " + prefix) + ":" + known +
                             ")");
    }

    static bool is_section(const std::string& key) {
        const std::string under = key + ".";
        for (const auto& k : board_keys())
            if (k.key.substr(0, under.size()) == under) return true;
        return false;
    }

    // Flattens the tree into dotted keys; refuses unknown keys with the known ones under the same prefix.
    void read(const internal::YamlNode& node, const std::string& prefix) {
        using N = internal::YamlNode::Kind;
        for (std::size_t i = 0; i < node.entries.size(); ++i) {
            const auto& [name, child] = node.entries[i];
            const int line = node.key_lines[i];
            const std::string key = prefix.empty() ? name : prefix + "." + name;
            const KeySpec* s = find_board_key(key);
            if (!s) {
                const bool empty = child.kind == N::scalar && child.scalar.kind == internal::YamlScalar::Kind::null;
                if (is_section(key) && child.kind == N::map) {
                    read(child, key);
                    continue;
                }
                if (is_section(key) && empty) continue;  // a section with every key commented out
                if (is_section(key)) throw BoardError(where, line, key, "must be a section (a map of keys)");
                unknown(key, prefix, line);
            }
            if (auto seen = lines.find(key); seen != lines.end())
                throw BoardError(where, line, key,
                                 "set twice (first at line " + std::to_string(seen->second) +
                                     "); each key may appear once");
            lines[key] = line;
            set_leaf(*s, key, child, line);
        }
    }

    void set_leaf(const KeySpec& s, const std::string& key, const internal::YamlNode& child, int line) {
        using N = internal::YamlNode::Kind;
        std::vector<std::string> items;
        bool is_list = false;
        auto scalar_text = [&](const internal::YamlNode& n) {
            if (n.kind != N::scalar)
                throw BoardError(where, n.line, key,
                                 "expected " + allowed(s) + ", found a " + (n.kind == N::map ? "map" : "list"));
            return item_text(n.scalar, s.type);
        };
        if (child.kind == N::list) {
            is_list = true;
            for (const auto& e : child.items) items.push_back(scalar_text(e));
        } else {
            items.push_back(scalar_text(child));
            if (s.type == T::strings) {
                is_list = true;
                if (items.front().empty()) items.clear();
            }
        }
        if (items.empty() && !is_list) items.push_back("");
        config.set_value(key, parse_value(s, items, is_list, where, lookup, base_dir, line));
    }
};

}  // namespace

std::string_view key_type_name(KeyType t) {
    switch (t) {
        case T::string:
            return "string";
        case T::path:
            return "path";
        case T::choice:
            return "choice";
        case T::integer:
            return "integer";
        case T::number:
            return "number";
        case T::boolean:
            return "boolean";
        case T::numbers:
            return "numbers";
        case T::strings:
            return "strings";
    }
    return "?";
}

const std::vector<KeySpec>& board_keys() {
    static const std::vector<KeySpec> table = make_table();
    return table;
}

const KeySpec* find_board_key(std::string_view key) {
    for (const auto& k : board_keys())
        if (k.key == key) return &k;
    return nullptr;
}

BoardConfig::BoardConfig() : BoardConfig(std::filesystem::path()) {}

BoardConfig::BoardConfig(std::filesystem::path file) : file_(std::move(file)) {
    const VariableLookup none = [](std::string_view) -> std::optional<std::string> { return std::nullopt; };
    for (const auto& k : board_keys()) {
        if (!k.has_default) continue;
        const bool list_type = k.type == T::numbers || k.type == T::strings;
        std::vector<std::string> items = list_type ? split_list(std::string(k.default_value))
                                                   : std::vector<std::string>{std::string(k.default_value)};
        values_[std::string(k.key)] = parse_value(k, items, list_type, "(defaults)", none, {});
    }
}

const KeySpec& BoardConfig::spec(std::string_view key) const {
    const KeySpec* s = find_board_key(key);
    if (!s) throw BoardError(file_.string(), std::string(key), "unknown key");
    return *s;
}

const BoardValue& BoardConfig::value(std::string_view key) const {
    spec(key);
    auto it = values_.find(key);
    if (it == values_.end()) throw BoardError(file_.string(), std::string(key), "is not set");
    return it->second;
}

bool BoardConfig::has(std::string_view key) const {
    spec(key);
    return values_.find(key) != values_.end();
}

namespace {
template <typename V>
const V& get_as(const BoardValue& v, const std::string& file, std::string_view key, const char* type) {
    if (const V* p = std::get_if<V>(&v)) return *p;
    throw BoardError(file, std::string(key), std::string("is not a ") + type + " key");
}
}  // namespace

const std::string& BoardConfig::text(std::string_view key) const {
    return get_as<std::string>(value(key), file_.string(), key, "text");
}
std::int64_t BoardConfig::integer(std::string_view key) const {
    return get_as<std::int64_t>(value(key), file_.string(), key, "integer");
}
double BoardConfig::number(std::string_view key) const {
    const BoardValue& v = value(key);
    if (const auto* i = std::get_if<std::int64_t>(&v)) return static_cast<double>(*i);
    return get_as<double>(v, file_.string(), key, "number");
}
bool BoardConfig::boolean(std::string_view key) const {
    return get_as<bool>(value(key), file_.string(), key, "boolean");
}
const std::vector<double>& BoardConfig::numbers(std::string_view key) const {
    return get_as<std::vector<double>>(value(key), file_.string(), key, "number list");
}
const std::vector<std::string>& BoardConfig::strings(std::string_view key) const {
    return get_as<std::vector<std::string>>(value(key), file_.string(), key, "text list");
}
std::string BoardConfig::text_or(std::string_view key, const std::string& fallback) const {
    return has(key) ? text(key) : fallback;
}

void BoardConfig::set(std::string_view key, std::string_view text_value, const VariableLookup& lookup) {
    const KeySpec* s = find_board_key(key);
    if (!s)
        throw BoardError(file_.string(), std::string(key),
                         "unknown key (see docs/hal.md for the board keys)");
    const bool list_type = s->type == T::numbers || s->type == T::strings;
    std::vector<std::string> items =
        list_type ? split_list(std::string(text_value)) : std::vector<std::string>{trim(text_value)};
    values_[std::string(key)] = parse_value(*s, items, list_type, file_.string(), lookup, {});
}

void BoardConfig::set_value(std::string_view key, BoardValue v) {
    spec(key);
    values_[std::string(key)] = std::move(v);
}

void BoardConfig::validate() const {
    const std::string f = file_.string();
    for (const auto& k : board_keys())
        if (k.required && !has(k.key)) throw BoardError(f, std::string(k.key), "missing (required)");
    auto need = [&](std::string_view key, const std::string& because) {
        if (!has(key) || (std::holds_alternative<std::string>(value(key)) && text(key).empty()))
            throw BoardError(f, std::string(key), "missing (required when " + because + ")");
    };
    if (text("camera.backend") == "sim" && text("camera.sim.source") == "path")
        need("camera.sim.path", "camera.backend is sim");
    validate_camera_controls(*this);
    if (text("gpio.backend") == "gpiod") {
        need("gpio.button.line", "gpio.backend is gpiod");
        const std::string chip = text("gpio.chip");
        for (const char* line_key : {"gpio.button.line", "gpio.led.line"}) {
            if (!has(line_key) || !has("gpio.chip_lines")) continue;
            const auto line = integer(line_key), lines = integer("gpio.chip_lines");
            if (line >= lines)
                throw BoardError(f, line_key,
                                 std::to_string(line) + " is not a line of " + chip + " (lines 0.." +
                                     std::to_string(lines - 1) + ")");
        }
        if (has("gpio.led.line") && integer("gpio.led.line") == integer("gpio.button.line"))
            throw BoardError(f, "gpio.led.line",
                             std::to_string(integer("gpio.led.line")) +
                                 " is the button's line too; the LED needs its own line");
    }
    if (boolean("downstream.modbus.enabled"))
        need("downstream.modbus.host", "downstream.modbus.enabled is true");
    if (boolean("downstream.udp.enabled")) need("downstream.udp.host", "downstream.udp.enabled is true");
    if (boolean("downstream.rtu.enabled")) need("downstream.rtu.device", "downstream.rtu.enabled is true");
    if (boolean("calibration.enabled") && !has("calibration.file")) {
        need("calibration.fc", "calibration.enabled is true and there is no calibration.file");
        need("calibration.cc", "calibration.enabled is true and there is no calibration.file");
        need("calibration.kc", "calibration.enabled is true and there is no calibration.file");
    }
}

std::vector<std::pair<std::string, std::string>> BoardConfig::entries() const {
    std::vector<std::pair<std::string, std::string>> out;
    for (const auto& k : board_keys())
        if (auto it = values_.find(k.key); it != values_.end())
            out.emplace_back(std::string(k.key), value_text(it->second));
    return out;
}

BoardConfig load_board(const std::filesystem::path& file, const std::vector<std::string>& overrides,
                       const VariableLookup& lookup) {
    const std::string where = file.string();
    std::error_code ec;
    if (!std::filesystem::exists(file, ec)) throw BoardError(where, "", "board file not found");
    if (std::filesystem::is_directory(file, ec))
        throw BoardError(where, "", "is a directory, not a board file");
    BoardConfig config(file);
    const internal::YamlNode root = internal::read_yaml_file(file);
    if (root.kind != internal::YamlNode::Kind::map)
        throw BoardError(where, root.line, "", "the top level must be a map of sections");
    TreeReader{where, lookup, file.parent_path(), config, {}}.read(root, "");
    for (const auto& o : overrides) {
        const auto eq = o.find('=');
        if (eq == std::string::npos || eq == 0)
            throw BoardError(where, "", "override '" + o + "' must be key=value");
        try {
            config.set(trim(o.substr(0, eq)), o.substr(eq + 1), lookup);
        } catch (const BoardError& e) {
            throw BoardError(where, e.key(), e.problem() + " (in --set " + o + ")");
        }
    }
    config.validate();
    return config;
}

std::filesystem::path board_files_dir() {
    if (const char* v = std::getenv("FACECAP_BOARD_DIR"); v && *v) return v;
    return FACECAP_BOARD_DIR;
}

}  // namespace facecap::board
