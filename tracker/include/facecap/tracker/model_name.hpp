// The rule for a model's name, the one place it is written: the unit's model store, the studio and the
// status registers all use it (the Modbus MODEL_NAME field holds 32 bytes).
#pragma once

#include <cstddef>
#include <string_view>

#include "facecap/expected.hpp"

namespace facecap::tracker {

inline constexpr std::size_t kMaxModelName = 32;

// 1 to 32 bytes of letters, digits, '_', '-' and '.', starting with a letter or digit: a file name that
// is no path, no hidden file and no command-line option. The refusal quotes the name and the rule.
Status check_model_name(std::string_view name);

}  // namespace facecap::tracker
