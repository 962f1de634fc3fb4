// Test helpers: locating the shared data and skipping (or failing in CI) when it is absent.
#pragma once

#include <filesystem>
#include <string>

#include <gtest/gtest.h>

namespace facecap::test {

// FACECAP_DATA from the environment, else the directory resolved at configure time.
std::filesystem::path data_dir();
std::filesystem::path eval_dir();
std::filesystem::path source_dir();
// Whether a missing data file must fail the test instead of skipping it (FACECAP_REQUIRE_DATA=1, set in CI).
bool data_required();
std::string read_file(const std::filesystem::path& p);

}  // namespace facecap::test

// Skips the test with a clear message if `relpath` is not under FACECAP_DATA (fails if data is required).
#define FACECAP_REQUIRE_DATA(relpath)                                                                     \
    do {                                                                                                  \
        const auto _p = ::facecap::test::data_dir() / (relpath);                                          \
        if (!std::filesystem::exists(_p)) {                                                               \
            if (::facecap::test::data_required()) FAIL() << "required data missing: " << _p.string();     \
            GTEST_SKIP() << "data not found: " << _p.string() << " (set FACECAP_DATA to the shared data)"; \
        }                                                                                                 \
    } while (0)
