// The one parser of tracker.init / --init, and the one rule for model names.
#include <gtest/gtest.h>

#include <string>

#include "facecap/tracker/init_spec.hpp"
#include "facecap/tracker/model_name.hpp"

namespace ft = facecap::tracker;
using Kind = ft::InitSpec::Kind;

TEST(InitSpec, EveryFormReadsAndWritesBack) {
    const std::pair<const char*, Kind> forms[] = {
        {"auto", Kind::Auto}, {"mean", Kind::Mean}, {"gsa:fits/a b.gsa", Kind::Gsa}, {"landmarks", Kind::Landmarks}};
    for (const auto& [text, kind] : forms) {
        const auto s = ft::parse_init_spec(text, true);
        ASSERT_TRUE(s.has_value()) << text << ": " << s.error();
        EXPECT_EQ(s->kind, kind) << text;
        EXPECT_EQ(s->text(), text);
    }
    EXPECT_EQ(ft::parse_init_spec("gsa:fits/a b.gsa", false)->gsa_file, "fits/a b.gsa");
}

TEST(InitSpec, TheUnitRefusesLandmarksAndEveryOtherText) {
    const auto unit = ft::parse_init_spec("landmarks", false);
    ASSERT_FALSE(unit.has_value());
    EXPECT_EQ(unit.error(), "'landmarks': expected auto, mean or gsa:FILE");
    const auto host = ft::parse_init_spec("Auto", true);
    ASSERT_FALSE(host.has_value());
    EXPECT_EQ(host.error(), "'Auto': expected auto, mean, landmarks or gsa:FILE");
    for (const char* bad : {"", "gsa", "gsa:", " auto", "mean "}) EXPECT_FALSE(ft::parse_init_spec(bad, true)) << bad;
    EXPECT_NE(ft::parse_init_spec("gsa:", false).error().find("names no file"), std::string::npos);
}

TEST(ModelName, OneRuleForTheUnitAndTheStudio) {
    EXPECT_TRUE(ft::check_model_name("franck-v1.2").ok());
    EXPECT_TRUE(ft::check_model_name(std::string(32, 'z')).ok());
    // A name the studio took before (up to 64 characters) that the unit's 32-byte register field cannot hold.
    const facecap::Status long_name = ft::check_model_name(std::string(40, 'a'));
    EXPECT_FALSE(long_name.ok());
    EXPECT_NE(long_name.error().find("40 bytes, at most 32"), std::string::npos) << long_name.error();
    EXPECT_NE(ft::check_model_name("../evil").error().find("path characters"), std::string::npos);
    EXPECT_NE(ft::check_model_name("a/b").error().find("path characters"), std::string::npos);
}
