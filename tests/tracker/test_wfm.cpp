// WFM reader: the real CANDIDE-3 file, and a table of corruptions that must be refused with a clear error.
#include <regex>
#include <string>

#include <gtest/gtest.h>

#include "facecap/tracker/candide_model.hpp"
#include "facecap/tracker/error.hpp"
#include "test_data.hpp"

namespace ft = facecap::tracker;
using facecap::test::data_dir;

namespace {
const char* kWfm = "candide3/candide3.wfm";

std::string wfm_text() { return facecap::test::read_file(data_dir() / kWfm); }

// Replaces the `n`-th (0-based) line of `text` with `replacement`.
std::string replace_line(const std::string& text, int n, const std::string& replacement) {
    std::size_t start = 0;
    for (int i = 0; i < n; ++i) start = text.find('\n', start) + 1;
    std::size_t end = text.find('\n', start);
    return text.substr(0, start) + replacement + text.substr(end);
}

int line_of(const std::string& text, const std::string& needle) {
    std::size_t pos = text.find(needle);
    int line = 0;
    for (std::size_t i = 0; i < pos; ++i) line += text[i] == '\n';
    return line;
}
}  // namespace

TEST(Wfm, RealModelCounts) {
    FACECAP_REQUIRE_DATA(kWfm);
    const auto m = ft::CandideModel::load(data_dir() / kWfm);
    EXPECT_EQ(m.vertex_count(), 113);
    EXPECT_EQ(m.face_count(), 184);
    EXPECT_EQ(m.animation_units.size(), 65u);
    EXPECT_EQ(m.shape_units.size(), 14u);
    EXPECT_EQ(m.version, "Candide-3.1.6");
    // First vertex and last face as in the file.
    EXPECT_DOUBLE_EQ(m.vertices[0].y(), 1.061);
    EXPECT_DOUBLE_EQ(m.vertices[0].z(), -0.371);
    EXPECT_EQ(m.faces[0], (ft::Triangle{0, 11, 1}));
}

TEST(Wfm, UnitNamesFromComments) {
    FACECAP_REQUIRE_DATA(kWfm);
    const auto m = ft::CandideModel::load(data_dir() / kWfm);
    EXPECT_EQ(m.animation_units[0].key, "AUV0");
    EXPECT_EQ(m.animation_units[0].name, "AUV0 Upper lip raiser (AU10)");
    EXPECT_EQ(m.animation_units[1].key, "AUV11");
    EXPECT_EQ(m.animation_units[1].name, "AUV11 Jaw drop (AU26/27)");
    EXPECT_EQ(m.animation_unit_index("AUV10"), 10);
    EXPECT_EQ(m.animation_units[11].key, "FAP3_open_jaw");
    EXPECT_EQ(m.shape_units[0].name, "Head height");
    EXPECT_EQ(m.shape_units[0].key, "Head_height");
    EXPECT_EQ(m.shape_units[13].name, "Chin width");
    EXPECT_EQ(m.shape_units[13].displacements.size(), 2u);
    EXPECT_EQ(m.animation_units[1].displacements.size(), 12u);  // jaw drop moves 12 vertices
    // Every key is unique so CSV columns are unambiguous.
    for (std::size_t i = 0; i < m.animation_units.size(); ++i)
        for (std::size_t j = i + 1; j < m.animation_units.size(); ++j)
            EXPECT_NE(m.animation_units[i].key, m.animation_units[j].key);
}

TEST(Wfm, CommentsMayHoldArbitraryBytes) {
    FACECAP_REQUIRE_DATA(kWfm);
    std::string text = wfm_text();
    std::string junk = "# \xff\xfe\x01\x80 binary \xc3 comment";
    junk.push_back('\0');
    junk += "tail";
    text.insert(0, junk + "\n");
    EXPECT_NO_THROW(ft::CandideModel::parse(text, "junk.wfm"));
}

struct Corruption {
    const char* name;
    std::string (*apply)(const std::string&);
    const char* expect;  // regex the message must match
};

void PrintTo(const Corruption& c, std::ostream* os) { *os << c.name; }

class WfmCorrupt : public ::testing::TestWithParam<Corruption> {};

TEST_P(WfmCorrupt, RefusedWithFileLineAndProblem) {
    FACECAP_REQUIRE_DATA(kWfm);
    const std::string bad = GetParam().apply(wfm_text());
    try {
        ft::CandideModel::parse(bad, "bad.wfm");
        FAIL() << "accepted a corrupt model: " << GetParam().name;
    } catch (const ft::InputError& e) {
        EXPECT_EQ(e.file(), "bad.wfm");
        EXPECT_TRUE(std::regex_search(e.what(), std::regex(GetParam().expect))) << e.what();
    }
}

const Corruption kCorruptions[] = {
    {"empty", [](const std::string&) { return std::string(); }, "^bad\\.wfm: unexpected end of file"},
    {"vertex count text",
     [](const std::string& t) { return replace_line(t, line_of(t, "113\n"), "lots"); },
     "^bad\\.wfm:39: vertex count: 'lots' is not an integer"},
    {"vertex count negative",
     [](const std::string& t) { return replace_line(t, line_of(t, "113\n"), "-5"); }, "bad\\.wfm:39: .*outside"},
    {"vertex missing a coordinate",
     [](const std::string& t) { return replace_line(t, 39, "0.000000    1.061000"); },
     "bad\\.wfm:40: vertex 0: expected 3 fields, found 2"},
    {"vertex not a number",
     [](const std::string& t) { return replace_line(t, 40, "0.174000    0.8x0000    -0.024000"); },
     "bad\\.wfm:41: vertex y: '0.8x0000' is not a number"},
    {"vertex nan", [](const std::string& t) { return replace_line(t, 40, "nan 0 0"); }, "bad\\.wfm:41: .*finite"},
    {"face index out of range",
     [](const std::string& t) { return replace_line(t, line_of(t, "0   11  1\n"), "0 11 113"); },
     "bad\\.wfm:[0-9]+: face 0: vertex index 113 is outside 0\\.\\.112"},
    {"face repeats vertex",
     [](const std::string& t) { return replace_line(t, line_of(t, "0   11  1\n"), "0 11 0"); },
     "face 0: repeats a vertex"},
    {"face count too big",
     [](const std::string& t) { return replace_line(t, line_of(t, "184\n"), "185"); }, "bad\\.wfm:[0-9]+: "},
    {"unit displaces a missing vertex",
     [](const std::string& t) {
         return replace_line(t, line_of(t, "7    0.000000    0.086957    0.021739"), "700 0 0.08 0.02");
     },
     "animation unit 0: vertex index 700 is outside"},
    {"unit displacement count larger than the model",
     [](const std::string& t) { return replace_line(t, line_of(t, "10\n7    0.0"), "1000"); },
     "animation unit 0 displacement count 1000 is outside"},
    {"global motion row short",
     [](const std::string& t) { return replace_line(t, line_of(t, "1.00000  1.00000  1.00000"), "1 1"); },
     "global motion row: expected 3 fields"},
    {"trailing data",
     [](const std::string& t) { return t + "\n42\n"; }, "unexpected data after the global motion"},
    {"no end marker",
     [](const std::string& t) { return t.substr(0, t.find("# END OF FILE")); }, "missing '# END OF FILE'"},
    {"NUL in data",
     [](const std::string& t) { return replace_line(t, 40, std::string("0.1 0.2\0 0.3", 12)); }, "NUL byte"},
};

INSTANTIATE_TEST_SUITE_P(Table, WfmCorrupt, ::testing::ValuesIn(kCorruptions),
                         [](const auto& param_info) {
                             std::string n = param_info.param.name;
                             for (char& c : n)
                                 if (!isalnum(static_cast<unsigned char>(c))) c = '_';
                             return n;
                         });

// Every cut of the file before its end marker is refused; none crashes or is silently accepted.
TEST(Wfm, EveryTruncationRefused) {
    FACECAP_REQUIRE_DATA(kWfm);
    const std::string text = wfm_text();
    const std::size_t marker = text.find("# END OF FILE");
    ASSERT_NE(marker, std::string::npos);
    int refused = 0;
    for (std::size_t cut = 0; cut < marker + 10; cut += (cut < 2000 ? 7 : 53)) {
        try {
            ft::CandideModel::parse(text.substr(0, cut), "cut.wfm");
            ADD_FAILURE() << "truncation at byte " << cut << " was accepted";
        } catch (const ft::InputError& e) {
            EXPECT_EQ(e.file(), "cut.wfm");
            ++refused;
        }
    }
    EXPECT_GT(refused, 700);
}

TEST(Wfm, MissingFileNamed) {
    try {
        ft::CandideModel::load("/nonexistent/model.wfm");
        FAIL();
    } catch (const ft::InputError& e) {
        EXPECT_EQ(std::string(e.what()), "/nonexistent/model.wfm: cannot open the model file");
    }
}
