// Session state machine: every state x event against the documented table, plus sequences and metadata.
#include <gtest/gtest.h>

#include "facecap/session/state_machine.hpp"

using namespace facecap::session;

namespace {

constexpr SessionState kStates[] = {SessionState::Idle, SessionState::Tracking, SessionState::Stopping,
                                    SessionState::Error};
constexpr SessionEvent kEvents[] = {SessionEvent::ButtonPress, SessionEvent::ControlStart,
                                    SessionEvent::ControlStop, SessionEvent::StopComplete,
                                    SessionEvent::Fault,       SessionEvent::ClearError};

// Drives a fresh machine into `s`; `open` chooses, for Error, whether a faulted session is still closing.
SessionStateMachine machine_in(SessionState s, bool open_in_error = false) {
    SessionStateMachine m;
    switch (s) {
        case SessionState::Idle:
            break;
        case SessionState::Tracking:
            m.handle(SessionEvent::ButtonPress);
            break;
        case SessionState::Stopping:
            m.handle(SessionEvent::ButtonPress);
            m.handle(SessionEvent::ButtonPress);
            break;
        case SessionState::Error:
            if (open_in_error) {
                m.handle(SessionEvent::ButtonPress);
                m.handle(SessionEvent::Fault);
            } else {
                m.handle(SessionEvent::Fault);
            }
            break;
    }
    EXPECT_EQ(m.state(), s);
    EXPECT_EQ(m.session_open(), s == SessionState::Tracking || s == SessionState::Stopping || open_in_error);
    return m;
}

struct Expected {
    SessionState next;
    bool start, stop, ignored;
};

// The table of docs/sessions.md, written out independently of the implementation.
Expected expected(SessionState s, SessionEvent e, bool open_in_error) {
    using S = SessionState;
    using E = SessionEvent;
    switch (s) {
        case S::Idle:
            if (e == E::ButtonPress || e == E::ControlStart) return {S::Tracking, true, false, false};
            if (e == E::Fault) return {S::Error, false, false, false};
            return {S::Idle, false, false, true};
        case S::Tracking:
            if (e == E::ButtonPress || e == E::ControlStop) return {S::Stopping, false, true, false};
            if (e == E::Fault) return {S::Error, false, true, false};
            return {S::Tracking, false, false, true};
        case S::Stopping:
            if (e == E::StopComplete) return {S::Idle, false, false, false};
            if (e == E::Fault) return {S::Error, false, false, false};
            return {S::Stopping, false, false, true};
        case S::Error:
            if (e == E::ClearError) return {open_in_error ? S::Stopping : S::Idle, false, false, false};
            if (e == E::StopComplete && open_in_error) return {S::Error, false, false, false};
            return {S::Error, false, false, true};
    }
    return {S::Error, false, false, true};
}

}  // namespace

TEST(SessionStateMachine, EveryStateTimesEveryEvent) {
    int cases = 0;
    for (SessionState s : kStates) {
        for (bool open : {false, true}) {
            if (open && s != SessionState::Error) continue;
            for (SessionEvent e : kEvents) {
                SessionStateMachine m = machine_in(s, open);
                SessionActions a = m.handle(e);
                Expected x = expected(s, e, open);
                SCOPED_TRACE(std::string(to_string(s)) + (open ? " (session closing)" : "") + " + " +
                             std::string(to_string(e)));
                EXPECT_EQ(a.state, x.next);
                EXPECT_EQ(m.state(), x.next);
                EXPECT_EQ(a.start_session, x.start);
                EXPECT_EQ(a.stop_session, x.stop);
                EXPECT_EQ(a.ignored, x.ignored);
                EXPECT_EQ(a.led, led_for(x.next));
                EXPECT_FALSE(a.start_session && a.stop_session);
                ++cases;
            }
        }
    }
    EXPECT_EQ(cases, 5 * 6);
}

TEST(SessionStateMachine, LedPatternsAreDistinctPerState) {
    EXPECT_EQ(led_for(SessionState::Idle), LedPattern::Heartbeat);
    EXPECT_EQ(led_for(SessionState::Tracking), LedPattern::Solid);
    EXPECT_EQ(led_for(SessionState::Stopping), LedPattern::FastBlink);
    EXPECT_EQ(led_for(SessionState::Error), LedPattern::ErrorFlash);
}

TEST(SessionStateMachine, ButtonTogglesTakesAndPressWhileStoppingIsIgnored) {
    SessionStateMachine m;
    EXPECT_TRUE(m.handle(SessionEvent::ButtonPress).start_session);
    EXPECT_TRUE(m.handle(SessionEvent::ButtonPress).stop_session);
    // A bounce or impatient second press while the take closes: no surprise take afterwards.
    SessionActions a = m.handle(SessionEvent::ButtonPress);
    EXPECT_TRUE(a.ignored);
    EXPECT_EQ(a.state, SessionState::Stopping);
    a = m.handle(SessionEvent::StopComplete);
    EXPECT_EQ(a.state, SessionState::Idle);
    EXPECT_FALSE(a.start_session);
    EXPECT_FALSE(m.session_open());
    EXPECT_TRUE(m.handle(SessionEvent::ButtonPress).start_session);
}

TEST(SessionStateMachine, ModbusAndButtonMix) {
    SessionStateMachine m;
    EXPECT_TRUE(m.handle(SessionEvent::ControlStart).start_session);
    EXPECT_TRUE(m.handle(SessionEvent::ControlStart).ignored);  // already tracking
    EXPECT_TRUE(m.handle(SessionEvent::ButtonPress).stop_session);
    EXPECT_TRUE(m.handle(SessionEvent::ControlStop).ignored);  // already stopping
    m.handle(SessionEvent::StopComplete);
    EXPECT_TRUE(m.handle(SessionEvent::ControlStop).ignored);  // nothing running
    EXPECT_EQ(m.state(), SessionState::Idle);
}

TEST(SessionStateMachine, FaultWhileTrackingStopsThenClearWaitsForTheClose) {
    SessionStateMachine m;
    m.handle(SessionEvent::ButtonPress);
    SessionActions a = m.handle(SessionEvent::Fault);
    EXPECT_TRUE(a.stop_session);  // keep what was recorded
    EXPECT_EQ(a.state, SessionState::Error);
    EXPECT_TRUE(m.handle(SessionEvent::ButtonPress).ignored);  // no take from Error
    // Cleared before the close finished: wait in Stopping, then Idle.
    EXPECT_EQ(m.handle(SessionEvent::ClearError).state, SessionState::Stopping);
    EXPECT_TRUE(m.handle(SessionEvent::ButtonPress).ignored);
    EXPECT_EQ(m.handle(SessionEvent::StopComplete).state, SessionState::Idle);

    // Close finished first, then cleared: straight to Idle.
    m.handle(SessionEvent::ButtonPress);
    m.handle(SessionEvent::Fault);
    EXPECT_FALSE(m.handle(SessionEvent::StopComplete).ignored);
    EXPECT_EQ(m.state(), SessionState::Error);
    EXPECT_FALSE(m.session_open());
    EXPECT_EQ(m.handle(SessionEvent::ClearError).state, SessionState::Idle);
}

TEST(SessionStateMachine, MetadataAppliesToTheNextTake) {
    SessionStateMachine m;
    m.set_take_metadata({"scene 1", "1", "Ana"});
    SessionActions a = m.handle(SessionEvent::ButtonPress);
    ASSERT_TRUE(a.start_session);
    EXPECT_EQ(a.take, (TakeMetadata{"scene 1", "1", "Ana"}));
    // Set during the take: the running take keeps its metadata, the next one gets the new values.
    m.set_take_metadata({"scene 1", "2", "Ana"});
    EXPECT_EQ(m.current_take(), (TakeMetadata{"scene 1", "1", "Ana"}));
    m.handle(SessionEvent::ButtonPress);
    m.handle(SessionEvent::StopComplete);
    EXPECT_EQ(m.current_take(), TakeMetadata{});
    a = m.handle(SessionEvent::ControlStart);
    EXPECT_EQ(a.take, (TakeMetadata{"scene 1", "2", "Ana"}));
    EXPECT_EQ(m.next_take(), (TakeMetadata{"scene 1", "2", "Ana"}));
}

TEST(SessionStateMachine, NamesForLogs) {
    EXPECT_EQ(to_string(SessionState::Stopping), "stopping");
    EXPECT_EQ(to_string(SessionEvent::ClearError), "clear_error");
    EXPECT_EQ(to_string(LedPattern::ErrorFlash), "error_flash");
}
