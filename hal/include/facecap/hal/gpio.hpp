// Gpio: a debounced start/stop button and a status LED, with backends by name (gpiod, sim).
#pragma once

#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "facecap/hal/clock.hpp"

namespace facecap::hal {

class SimTimeline;

// A GPIO chip or line that cannot be opened or requested; what() names the chip, line and reason.
class GpioError : public std::runtime_error {
  public:
    using std::runtime_error::runtime_error;
};

enum class LedState { off, idle, tracking, error };
std::string_view led_state_name(LedState s);
// The LED level `since_ns` after the state was set: off dark; idle a 100 ms blink every 2 s;
// tracking steady on; error 4 Hz at half duty.
bool led_level(LedState s, Nanos since_ns);

struct ButtonEvent {
    enum class Kind { press, release };
    Kind kind = Kind::press;
    Nanos time_ns = 0;          // monotonic time of the edge that began the settled level
    std::uint64_t presses = 0;  // presses so far, this one included
    std::string origin;         // "gpio", "socket", "script:<label>", "edge"
};

// Debounces one button: a level counts once it has held for `window_ns` without another edge, so a
// burst of contact bounce inside the window gives a single press. Pure and clock-free: the caller feeds
// raw edges and asks for due events with the current time.
class Debouncer {
  public:
    explicit Debouncer(Nanos window_ns, bool pressed_at_start = false);
    void edge(bool pressed, Nanos time_ns);
    // The debounced change that has settled by `now_ns`, if any, with the time of its last raw edge.
    std::optional<std::pair<ButtonEvent::Kind, Nanos>> poll(Nanos now_ns);
    // When poll() will next have something to report (nullopt: nothing pending).
    std::optional<Nanos> deadline() const;
    bool pressed() const { return stable_; }
    Nanos window_ns() const { return window_; }

  private:
    Nanos window_;
    bool stable_;
    bool raw_;
    Nanos last_edge_ = 0;
};

enum class ButtonBias { as_is, disabled, pull_up, pull_down };

struct GpioOptions {
    Clock* clock = nullptr;          // required by sim; gpiod uses the system clock
    std::string chip = "gpiochip0";  // gpiod: name, path or number of the chip
    int button_line = -1;            // gpiod: line offset on the chip (required)
    bool button_active_low = true;   // a button to ground with a pull-up reads low when pressed
    ButtonBias button_bias = ButtonBias::pull_up;
    Nanos debounce_ns = 30'000'000;
    int led_line = -1;  // < 0: no LED
    bool led_active_low = false;
    std::string consumer = "facecap";
    std::string sim_script;  // sim: scripted presses, e.g. "start@frame:0, stop@end"
    // sim: the frames and end of stream that `frame:N` and `end` items wait for (board::make_devices links it
    // to the camera). Without one, a script with such items is refused.
    std::shared_ptr<SimTimeline> sim_timeline;
};

class Gpio {
  public:
    virtual ~Gpio() = default;
    virtual std::string_view backend() const = 0;
    // The next debounced event if one is due (never blocks).
    virtual std::optional<ButtonEvent> poll_event() = 0;
    // Waits up to timeout_ns of real time for an event (sim: scripted times are reached on its Clock).
    virtual std::optional<ButtonEvent> wait_event(Nanos timeout_ns) = 0;
    virtual void set_led(LedState s) = 0;
    virtual LedState led() const = 0;
    virtual std::uint64_t press_count() const = 0;
};

// A step of the sim GPIO's timeline.
struct ScriptedPress {
    enum class When { frame, time, end };
    When when = When::frame;
    std::uint64_t frame = 0;  // When::frame: press once the SimTimeline has reached frame `frame`
    Nanos time_ns = 0;        // When::time: press at this offset from the Gpio's creation, on its Clock
    std::string label;        // "start", "stop", ... (reported as origin "script:<label>")
    Nanos hold_ns = 0;        // the button is released this long after the press, on the Gpio's Clock
};
// "item, item, ...", item = [label@](frame:N | t:SECONDS[s|ms] | end)[+HOLD], HOLD = SECONDS[s|ms]
// (how long the button stays down; default 0: released at once). Throws std::invalid_argument naming
// the bad item and the accepted forms.
std::vector<ScriptedPress> parse_gpio_script(std::string_view script);

using GpioFactory = std::function<std::unique_ptr<Gpio>(const GpioOptions&)>;
void register_gpio_backend(const std::string& name, GpioFactory factory);
std::vector<std::string> gpio_backends();
// Throws GpioError "unknown gpio backend 'x' (known: ...)" or the backend's own error.
std::unique_ptr<Gpio> create_gpio(const std::string& backend, const GpioOptions& options);

}  // namespace facecap::hal
