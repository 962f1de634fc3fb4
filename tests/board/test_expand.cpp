// ${VAR} expansion in board files.
#include <map>

#include <gtest/gtest.h>

#include "facecap/board/expand.hpp"

using facecap::board::expand_variables;

namespace {
facecap::board::VariableLookup table(std::map<std::string, std::string> m) {
    return [m](std::string_view k) -> std::optional<std::string> {
        auto it = m.find(std::string(k));
        if (it == m.end()) return std::nullopt;
        return it->second;
    };
}
}  // namespace

TEST(Expand, Replaces) {
    auto l = table({{"FACECAP_DATA", "/d"}, {"X", "1"}});
    EXPECT_EQ(expand_variables("${FACECAP_DATA}/talking_face/images", l), "/d/talking_face/images");
    EXPECT_EQ(expand_variables("a${X}b${X}", l), "a1b1");
    EXPECT_EQ(expand_variables("cost $$5", l), "cost $5");
    EXPECT_EQ(expand_variables("plain", l), "plain");
}

TEST(Expand, Fallbacks) {
    auto l = table({{"HOME", "/h"}});
    EXPECT_EQ(expand_variables("${RUN:-/tmp}/x.sock", l), "/tmp/x.sock");
    EXPECT_EQ(expand_variables("${HOME:-/tmp}/x", l), "/h/x");
    EXPECT_EQ(expand_variables("${A:-${HOME}/d}", l), "/h/d");
    EXPECT_EQ(expand_variables("${A:-}", l), "");
    EXPECT_THROW(expand_variables("${A:-${B}}", l), std::invalid_argument);
    EXPECT_THROW(expand_variables("${A:-x", l), std::invalid_argument);
}

TEST(Expand, Errors) {
    auto l = table({});
    EXPECT_THROW(expand_variables("${NOPE}", l), std::invalid_argument);
    EXPECT_THROW(expand_variables("${OPEN", l), std::invalid_argument);
    EXPECT_THROW(expand_variables("$X", l), std::invalid_argument);
    EXPECT_THROW(expand_variables("${}", l), std::invalid_argument);
    EXPECT_THROW(expand_variables("${A-B}", l), std::invalid_argument);
    try {
        expand_variables("${MISSING_VAR}/x", l);
    } catch (const std::invalid_argument& e) {
        EXPECT_NE(std::string(e.what()).find("MISSING_VAR"), std::string::npos);
    }
}
