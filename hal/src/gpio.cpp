// GPIO common parts: LED patterns, the debouncer, the sim script parser and the backend registry.
#include "facecap/hal/gpio.hpp"

#include <cctype>
#include <cmath>
#include <map>
#include <mutex>

#include "facecap/hal/internal/backends.hpp"

namespace facecap::hal {

std::string_view led_state_name(LedState s) {
    switch (s) {
        case LedState::off:
            return "off";
        case LedState::idle:
            return "idle";
        case LedState::tracking:
            return "tracking";
        case LedState::error:
            return "error";
    }
    return "?";
}

bool led_level(LedState s, Nanos since_ns) {
    constexpr Nanos ms = 1'000'000;
    const Nanos t = since_ns < 0 ? 0 : since_ns;
    switch (s) {
        case LedState::off:
            return false;
        case LedState::idle:
            return t % (2000 * ms) < 100 * ms;
        case LedState::tracking:
            return true;
        case LedState::error:
            return t % (250 * ms) < 125 * ms;
    }
    return false;
}

Debouncer::Debouncer(Nanos window_ns, bool pressed_at_start)
    : window_(window_ns < 0 ? 0 : window_ns), stable_(pressed_at_start), raw_(pressed_at_start) {}

void Debouncer::edge(bool pressed, Nanos time_ns) {
    if (pressed == raw_) return;  // a repeated level is no edge
    raw_ = pressed;
    last_edge_ = time_ns;
}

std::optional<std::pair<ButtonEvent::Kind, Nanos>> Debouncer::poll(Nanos now_ns) {
    if (raw_ == stable_ || now_ns - last_edge_ < window_) return std::nullopt;
    stable_ = raw_;
    return std::make_pair(stable_ ? ButtonEvent::Kind::press : ButtonEvent::Kind::release, last_edge_);
}

std::optional<Nanos> Debouncer::deadline() const {
    if (raw_ == stable_) return std::nullopt;
    return last_edge_ + window_;
}

std::vector<ScriptedPress> parse_gpio_script(std::string_view script) {
    std::vector<ScriptedPress> out;
    auto trim = [](std::string_view s) {
        while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
        while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
        return s;
    };
    if (trim(script).empty()) return out;
    std::vector<std::string_view> items;
    for (std::size_t pos = 0;;) {
        const std::size_t comma = script.find(',', pos);
        items.push_back(
            trim(script.substr(pos, comma == std::string_view::npos ? std::string_view::npos : comma - pos)));
        if (comma == std::string_view::npos) break;
        pos = comma + 1;
    }
    for (const std::string_view item : items) {
        if (item.empty())
            throw std::invalid_argument("gpio script '" + std::string(script) + "': empty item");
        auto bad = [&](const std::string& why) {
            return std::invalid_argument("gpio script item '" + std::string(item) + "': " + why +
                                         " (write [label@]frame:N, [label@]t:SECONDS[s|ms] or [label@]end, "
                                         "optionally +HOLD with HOLD = SECONDS[s|ms])");
        };
        ScriptedPress p;
        std::string_view spec = item;
        if (const auto at = item.find('@'); at != std::string_view::npos) {
            p.label = std::string(trim(item.substr(0, at)));
            spec = trim(item.substr(at + 1));
            if (p.label.empty()) throw bad("empty label");
            for (char c : p.label)
                if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-'))
                    throw bad("bad label");
        } else {
            p.label = "press";
        }
        // Seconds with an optional s / ms suffix; nullopt when `v` is not a non-negative number.
        auto seconds_ns = [](std::string v) -> std::optional<Nanos> {
            double scale = 1e9;
            if (v.size() > 2 && v.substr(v.size() - 2) == "ms") {
                scale = 1e6;
                v.resize(v.size() - 2);
            } else if (!v.empty() && v.back() == 's') {
                v.pop_back();
            }
            std::size_t used = 0;
            double seconds = 0;
            try {
                seconds = std::stod(v, &used);
            } catch (const std::exception&) {
                used = 0;
            }
            if (v.empty() || used != v.size() || !(seconds >= 0) || !std::isfinite(seconds) || seconds > 1e6)
                return std::nullopt;
            return static_cast<Nanos>(std::llround(seconds * scale));
        };
        if (const auto plus = spec.find('+'); plus != std::string_view::npos) {
            const auto hold = seconds_ns(std::string(trim(spec.substr(plus + 1))));
            if (!hold) throw bad("hold time must be a non-negative number of seconds");
            p.hold_ns = *hold;
            spec = trim(spec.substr(0, plus));
        }
        if (spec == "end") {
            p.when = ScriptedPress::When::end;
        } else if (spec.substr(0, 6) == "frame:") {
            const std::string n(spec.substr(6));
            if (n.empty() || n.find_first_not_of("0123456789") != std::string::npos)
                throw bad("frame number must be a whole number");
            p.when = ScriptedPress::When::frame;
            p.frame = std::stoull(n);
        } else if (spec.substr(0, 2) == "t:") {
            const auto t = seconds_ns(std::string(spec.substr(2)));
            if (!t) throw bad("time must be a non-negative number");
            p.when = ScriptedPress::When::time;
            p.time_ns = *t;
        } else {
            throw bad("unknown step");
        }
        out.push_back(std::move(p));
    }
    return out;
}

namespace {
struct Registry {
    std::mutex mu;
    std::map<std::string, GpioFactory> factories;
};
Registry& registry() {
    static Registry* r = [] {
        auto* reg = new Registry;
        reg->factories["sim"] = internal::make_sim_gpio;
        reg->factories["gpiod"] = internal::make_gpiod_gpio;
        return reg;
    }();
    return *r;
}
}  // namespace

void register_gpio_backend(const std::string& name, GpioFactory factory) {
    auto& r = registry();
    std::lock_guard lock(r.mu);
    r.factories[name] = std::move(factory);
}

std::vector<std::string> gpio_backends() {
    auto& r = registry();
    std::lock_guard lock(r.mu);
    std::vector<std::string> names;
    for (const auto& [name, f] : r.factories) names.push_back(name);
    return names;
}

std::unique_ptr<Gpio> create_gpio(const std::string& backend, const GpioOptions& options) {
    GpioFactory factory;
    {
        auto& r = registry();
        std::lock_guard lock(r.mu);
        if (auto it = r.factories.find(backend); it != r.factories.end()) factory = it->second;
    }
    if (!factory) {
        std::string known;
        for (const auto& n : gpio_backends()) known += (known.empty() ? "" : ", ") + n;
        throw GpioError("unknown gpio backend '" + backend + "' (known: " + known + ")");
    }
    return factory(options);
}

}  // namespace facecap::hal
