// ${VAR} expansion for board-file values, from the environment or a given lookup.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <string_view>

namespace facecap::board {

using VariableLookup = std::function<std::optional<std::string>(std::string_view name)>;

// Replaces every ${NAME} in `value`; ${NAME:-fallback} uses `fallback` (itself expanded) when NAME is
// unset or empty. Throws std::invalid_argument naming an unset variable or an unterminated reference.
// "$$" stands for a literal '$'.
std::string expand_variables(std::string_view value, const VariableLookup& lookup);
// The process environment, with FACECAP_DATA defaulting to the directory found at configure time.
VariableLookup environment_lookup();

}  // namespace facecap::board
