// GSA files: byte-exact round trip, exact float values, and refusal of malformed files.
#include <filesystem>
#include <random>
#include <regex>

#include <gtest/gtest.h>

#include "facecap/tracker/error.hpp"
#include "facecap/tracker/gsa.hpp"
#include "test_data.hpp"

namespace ft = facecap::tracker;

namespace {
ft::Gsa random_gsa(std::mt19937& rng, int shapes, int anims) {
    std::uniform_real_distribution<float> u(-1.0f, 1.0f);
    ft::Gsa g;
    g.tx = 360 + 200 * u(rng);
    g.ty = 288 + 200 * u(rng);
    g.rx = 30 * u(rng);
    g.ry = 60 * u(rng);
    g.rz = 20 * u(rng);
    g.zx = g.zy = g.zz = 150 + 50 * u(rng);
    for (int i = 0; i < shapes; ++i) g.shape.push_back(u(rng) * 1.5f);
    for (int i = 0; i < anims; ++i) g.animation.push_back(i % 3 ? 0.0f : u(rng));
    return g;
}
}  // namespace

// Property over many random parameter sets: format -> parse gives the same floats, and formatting
// that again gives the same bytes.
TEST(Gsa, RoundTripExact) {
    std::mt19937 rng(42);
    for (int trial = 0; trial < 500; ++trial) {
        const ft::Gsa g = random_gsa(rng, 14, 65);
        const std::string text = ft::format_gsa(g);
        const ft::Gsa back = ft::parse_gsa(text, "mem.gsa");
        ASSERT_EQ(back, g) << text;
        ASSERT_EQ(ft::format_gsa(back), text);
    }
}

TEST(Gsa, FileRoundTripByteExact) {
    std::mt19937 rng(7);
    const ft::Gsa g = random_gsa(rng, 14, 65);
    const auto dir = std::filesystem::temp_directory_path() / ("facecap_gsa_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir);
    ft::write_gsa(dir / "a.gsa", g);
    const std::string bytes = facecap::test::read_file(dir / "a.gsa");
    ft::write_gsa(dir / "b.gsa", ft::read_gsa(dir / "a.gsa"));
    EXPECT_EQ(facecap::test::read_file(dir / "b.gsa"), bytes);
    EXPECT_FALSE(std::filesystem::exists(dir / "a.gsa.tmp"));
    std::filesystem::remove_all(dir);
}

TEST(Gsa, LayoutAsThesisTable) {
    ft::Gsa g;
    g.tx = 1.5f, g.ty = 2, g.rx = 3, g.ry = 4, g.rz = 5, g.zx = g.zy = g.zz = 50;
    g.shape = {0.25f};
    g.animation = {0, -0.5f};
    EXPECT_EQ(ft::format_gsa(g),
              "# GLOBAL MOTION:\n1.5 2 0\n3 4 5\n50 50 50\n# SHAPE PARAMETERS:\n1\n0.25\n"
              "# ANIMATION PARAMETERS:\n2\n0\n-0.5\n# END OF FILE\n");
}

TEST(Gsa, GlobalValuesMaySpanOneLine) {
    const auto g = ft::parse_gsa("1 2 0 3 4 5 7 7 7\n0\n0\n# END OF FILE\n", "one.gsa");
    EXPECT_EQ(g.tx, 1);
    EXPECT_EQ(g.rz, 5);
    EXPECT_EQ(g.zz, 7);
}

struct BadGsa {
    const char* name;
    const char* text;
    const char* expect;
};

void PrintTo(const BadGsa& c, std::ostream* os) { *os << c.name; }

class GsaCorrupt : public ::testing::TestWithParam<BadGsa> {};

TEST_P(GsaCorrupt, Refused) {
    try {
        ft::parse_gsa(GetParam().text, "bad.gsa");
        FAIL() << "accepted: " << GetParam().name;
    } catch (const ft::InputError& e) {
        EXPECT_TRUE(std::regex_search(e.what(), std::regex(GetParam().expect))) << e.what();
    }
}

const BadGsa kBad[] = {
    {"empty", "", "^bad\\.gsa: unexpected end of file"},
    {"short global", "1 2 0\n3 4 5\n", "^bad\\.gsa: unexpected end of file .*global"},
    {"too many global", "1 2 0 3 4 5 7 7 7 7\n", "^bad\\.gsa:1: global motion: more than 9"},
    {"text value", "1 2 0\n3 x 5\n7 7 7\n0\n0\n# END OF FILE\n", "^bad\\.gsa:2: global motion value 4: 'x'"},
    {"tz nonzero", "1 2 3\n0 0 0\n7 7 7\n0\n0\n# END OF FILE\n", "^bad\\.gsa:1: .*tz must be 0"},
    {"unequal scale", "1 2 0\n0 0 0\n7 7 8\n0\n0\n# END OF FILE\n", "zx, zy and zz must be equal"},
    {"zero scale", "1 2 0\n0 0 0\n0 0 0\n0\n0\n# END OF FILE\n", "scale must be positive"},
    {"negative count", "1 2 0\n0 0 0\n7 7 7\n-1\n", "^bad\\.gsa:4: shape parameter count: -1 is outside"},
    {"truncated shape", "1 2 0\n0 0 0\n7 7 7\n3\n0.1\n0.2\n", "end of file .*shape parameter 2"},
    {"two values on a line", "1 2 0\n0 0 0\n7 7 7\n2\n0.1 0.2\n", "^bad\\.gsa:5: shape parameter 0: expected 1 field"},
    {"overflow", "1 2 0\n0 0 0\n7 7 7\n1\n1e99\n0\n# END OF FILE\n", "^bad\\.gsa:5: .*out of float range"},
    {"trailing data", "1 2 0\n0 0 0\n7 7 7\n0\n0\n5\n# END OF FILE\n", "^bad\\.gsa:6: unexpected data"},
    {"no end marker", "1 2 0\n0 0 0\n7 7 7\n0\n0\n", "missing '# END OF FILE'"},
};

INSTANTIATE_TEST_SUITE_P(Table, GsaCorrupt, ::testing::ValuesIn(kBad), [](const auto& param_info) {
    std::string n = param_info.param.name;
    for (char& c : n)
        if (!isalnum(static_cast<unsigned char>(c))) c = '_';
    return n;
});

TEST(Gsa, EveryTruncationRefused) {
    std::mt19937 rng(3);
    const std::string text = ft::format_gsa(random_gsa(rng, 14, 65));
    const std::size_t marker = text.find("# END OF FILE");
    for (std::size_t cut = 0; cut < marker + 10; ++cut)
        EXPECT_THROW(ft::parse_gsa(text.substr(0, cut), "cut.gsa"), ft::InputError) << "cut at " << cut;
}
