// The sim GPIO: scripted presses (at frame n or the end of stream of the SimTimeline, at time t on the
// Clock), presses made by the application (a control socket) and injected raw edges, debounced and timed
// on the Clock.
#include <algorithm>

#include "facecap/hal/internal/backends.hpp"
#include "facecap/hal/internal/gpio_base.hpp"
#include "facecap/hal/sim_gpio.hpp"
#include "facecap/hal/sim_timeline.hpp"

namespace facecap::hal {
namespace {

class SimGpioImpl final : public SimGpio {
  public:
    explicit SimGpioImpl(const GpioOptions& o)
        : clock_(o.clock), timeline_(o.sim_timeline), debouncer_(o.debounce_ns) {
        if (!clock_) throw GpioError("sim gpio: no Clock given");
        try {
            script_ = parse_gpio_script(o.sim_script);
        } catch (const std::invalid_argument& e) {
            throw GpioError(std::string("sim gpio: ") + e.what());
        }
        for (const ScriptedPress& p : script_)
            if (p.when != ScriptedPress::When::time && !timeline_)
                throw GpioError("sim gpio: the script's frame: and end items need the camera's timeline "
                                "(board::make_devices links them)");
        fired_.assign(script_.size(), false);
        t0_ = clock_->monotonic_ns();
        led_since_ = t0_;
    }

    std::string_view backend() const override { return "sim"; }

    std::optional<ButtonEvent> poll_event() override {
        collect(clock_->monotonic_ns());
        return events_.pop();
    }

    std::optional<ButtonEvent> wait_event(Nanos timeout_ns) override {
        if (auto e = poll_event()) return e;
        const Nanos now = clock_->monotonic_ns();
        if (const auto due = next_due(); due && *due <= now + timeout_ns) {
            clock_->sleep_until(*due);
            if (auto e = poll_event()) return e;
        }
        return events_.wait(timeout_ns);
    }

    void set_led(LedState s) override {
        std::lock_guard lock(mu_);
        if (s != led_) led_since_ = clock_->monotonic_ns();
        led_ = s;
    }
    LedState led() const override {
        std::lock_guard lock(mu_);
        return led_;
    }
    std::uint64_t press_count() const override { return events_.presses(); }

    void press(const std::string& origin) override {
        std::lock_guard lock(mu_);
        const Nanos now = clock_->monotonic_ns();
        events_.push(ButtonEvent::Kind::press, now, origin);
        events_.push(ButtonEvent::Kind::release, now, origin);
    }

    void hold(Nanos hold_ns, const std::string& origin) override {
        std::lock_guard lock(mu_);
        const Nanos now = clock_->monotonic_ns();
        events_.push(ButtonEvent::Kind::press, now, origin);
        releases_.push_back({now + hold_ns, origin});
    }

    void inject_edge(bool pressed) override {
        std::lock_guard lock(mu_);
        debouncer_.edge(pressed, clock_->monotonic_ns());
    }

  private:
    // A scripted press at `t`; its release at once or after the item's hold time.
    void press_at(std::size_t i, Nanos t) {
        fired_[i] = true;
        const std::string origin = "script:" + script_[i].label;
        events_.push(ButtonEvent::Kind::press, t, origin);
        if (script_[i].hold_ns == 0)
            events_.push(ButtonEvent::Kind::release, t, origin);
        else
            releases_.push_back({t + script_[i].hold_ns, origin});
    }

    // Items waiting on the timeline that it has reached, pressed now (mu_ held). `<=`: a press scripted for
    // a frame the camera dropped still happens at the next frame.
    void fire_reached(Nanos now) {
        if (!timeline_) return;
        const std::optional<std::uint64_t> last = timeline_->last_frame();
        const bool ended = timeline_->ended();
        for (std::size_t i = 0; i < script_.size(); ++i) {
            if (fired_[i]) continue;
            const ScriptedPress& p = script_[i];
            if ((p.when == ScriptedPress::When::frame && last && p.frame <= *last) ||
                (p.when == ScriptedPress::When::end && ended))
                press_at(i, now);
        }
    }

    // Releases whose time has come (mu_ held).
    void release_due(Nanos now) {
        std::stable_sort(releases_.begin(), releases_.end(),
                         [](const auto& a, const auto& b) { return a.first < b.first; });
        while (!releases_.empty() && releases_.front().first <= now) {
            events_.push(ButtonEvent::Kind::release, releases_.front().first, releases_.front().second);
            releases_.erase(releases_.begin());
        }
    }

    // Frames and the end of stream reached, scripted times that have come, and settled edges.
    void collect(Nanos now) {
        std::lock_guard lock(mu_);
        fire_reached(now);
        std::vector<std::size_t> due;
        for (std::size_t i = 0; i < script_.size(); ++i)
            if (!fired_[i] && script_[i].when == ScriptedPress::When::time && t0_ + script_[i].time_ns <= now)
                due.push_back(i);
        std::stable_sort(due.begin(), due.end(),
                         [&](auto a, auto b) { return script_[a].time_ns < script_[b].time_ns; });
        for (auto i : due) press_at(i, t0_ + script_[i].time_ns);
        release_due(now);
        if (auto e = debouncer_.poll(now)) events_.push(e->first, e->second, "edge");
    }

    std::optional<Nanos> next_due() {
        std::lock_guard lock(mu_);
        std::optional<Nanos> due = debouncer_.deadline();
        for (const auto& r : releases_)
            if (!due || r.first < *due) due = r.first;
        for (std::size_t i = 0; i < script_.size(); ++i)
            if (!fired_[i] && script_[i].when == ScriptedPress::When::time) {
                const Nanos t = t0_ + script_[i].time_ns;
                if (!due || t < *due) due = t;
            }
        return due;
    }

    Clock* clock_;
    std::shared_ptr<SimTimeline> timeline_;
    mutable std::mutex mu_;
    std::vector<ScriptedPress> script_;
    std::vector<bool> fired_;
    Debouncer debouncer_;
    Nanos t0_ = 0;
    LedState led_ = LedState::off;
    Nanos led_since_ = 0;
    internal::GpioBase events_;
    std::vector<std::pair<Nanos, std::string>> releases_;  // scheduled releases of held presses
};

}  // namespace

std::unique_ptr<SimGpio> make_sim_gpio(const GpioOptions& options) {
    return std::make_unique<SimGpioImpl>(options);
}

namespace internal {
std::unique_ptr<Gpio> make_sim_gpio(const GpioOptions& options) {
    return hal::make_sim_gpio(options);
}
}  // namespace internal

}  // namespace facecap::hal
