// Expected<T> and Status: a value, or the reason it could not be had (docs/architecture.md, "One error
// style"). For work off the hot path that a request may be refused for: the caller must look at it.
#pragma once

#include <string>
#include <utility>
#include <variant>

namespace facecap {

// The reason of a refusal, written for the person who reads it (a log line, a command reply, a CLI error).
struct Unexpected {
    std::string reason;
};

template <typename T>
class [[nodiscard]] Expected {
  public:
    Expected(T value) : v_(std::move(value)) {}   // NOLINT(google-explicit-constructor): a value is success
    Expected(Unexpected e) : v_(std::move(e)) {}  // NOLINT(google-explicit-constructor)

    bool has_value() const { return v_.index() == 0; }
    explicit operator bool() const { return has_value(); }
    const T& value() const& { return std::get<0>(v_); }
    T&& value() && { return std::get<0>(std::move(v_)); }
    const T& operator*() const& { return value(); }
    const T* operator->() const { return &value(); }
    // The reason; only when !has_value().
    const std::string& error() const { return std::get<1>(v_).reason; }

  private:
    std::variant<T, Unexpected> v_;
};

// Success without a value, or the reason of the refusal.
class [[nodiscard]] Status {
  public:
    Status() = default;                                                     // success
    Status(Unexpected e) : reason_(std::move(e.reason)), failed_(true) {}  // NOLINT(google-explicit-constructor)

    bool ok() const { return !failed_; }
    explicit operator bool() const { return ok(); }
    // The reason; "" when ok().
    const std::string& error() const { return reason_; }

  private:
    std::string reason_;
    bool failed_ = false;
};

}  // namespace facecap
