// Board files are ordinary YAML: each valid form reads as PyYAML's safe loader reads it (compared leaf by
// leaf with tests/board/pyyaml_leaves.py), duplicate keys are refused with file:line and key, and boards
// written for cv::FileStorage (%YAML:1.0) still load.
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "facecap/board/config.hpp"

using namespace facecap;
using board::BoardError;
namespace fs = std::filesystem;

namespace {

fs::path temp_dir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    fs::path d =
        fs::temp_directory_path() / ("fcy_" + std::string(info->name()) + "_" + std::to_string(::getpid()));
    fs::remove_all(d);
    fs::create_directories(d);
    return d;
}

fs::path write(const fs::path& dir, const std::string& name, const std::string& text) {
    std::ofstream(dir / name, std::ios::binary) << text;
    return dir / name;
}

const board::VariableLookup kNoVariables = [](std::string_view) -> std::optional<std::string> {
    return std::nullopt;
};

const std::string kCamera = R"(camera:
  backend: sim
  width: 720
  height: 576
  fps: 25
  sim:
    path: /frames
)";
const std::string kRest = "gpio:\n  backend: sim\nmodel:\n  path: /m.fcm\n";

struct Leaf {
    std::string index, kind, text;
};

std::string unescape(const std::string& s) {
    std::string out;
    for (std::size_t i = 0; i < s.size(); ++i) {
        if (s[i] == '\\' && i + 1 < s.size()) {
            const char c = s[++i];
            out += c == 't' ? '\t' : c == 'n' ? '\n' : c;
        } else {
            out += s[i];
        }
    }
    return out;
}

bool have_pyyaml() {
    return std::system("/usr/bin/python3 -c 'import yaml' 2>/dev/null") == 0;
}

// PyYAML's leaves of `file` (key -> scalar or list items).
std::map<std::string, std::vector<Leaf>> pyyaml_leaves(const fs::path& file) {
    const std::string cmd =
        "/usr/bin/python3 " FACECAP_SOURCE_DIR "/tests/board/pyyaml_leaves.py '" + file.string() + "'";
    FILE* p = ::popen(cmd.c_str(), "r");
    std::map<std::string, std::vector<Leaf>> out;
    if (!p) return out;
    std::string all;
    char buf[4096];
    for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, p)) > 0;) all.append(buf, n);
    EXPECT_EQ(::pclose(p), 0) << "PyYAML could not read " << file;
    std::stringstream ss(all);
    for (std::string line; std::getline(ss, line);) {
        std::vector<std::string> f;
        std::stringstream ls(line);
        for (std::string x; std::getline(ls, x, '\t');) f.push_back(x);
        while (f.size() < 4) f.emplace_back();
        auto& leaves = out[f[0]];
        if (f[1] != "#") leaves.push_back({f[1], f[2], unescape(f[3])});
    }
    return out;
}

double py_number(const Leaf& l) {
    EXPECT_TRUE(l.kind == "int" || l.kind == "float") << l.kind << " " << l.text;
    return std::strtod(l.text.c_str(), nullptr);
}

// Every board key PyYAML finds in `file` has the same value in facecap's reading.
void expect_same_as_pyyaml(const fs::path& file, const board::BoardConfig& b) {
    const auto leaves = pyyaml_leaves(file);
    ASSERT_FALSE(leaves.empty());
    for (const auto& [key, items] : leaves) {
        const auto* s = board::find_board_key(key);
        if (!s) continue;  // a section left empty
        SCOPED_TRACE(key);
        using T = board::KeyType;
        const bool list = !items.empty() && items.front().index != "-";
        switch (s->type) {
            case T::string:
            case T::path:
            case T::choice:
                ASSERT_EQ(items.size(), 1u);
                EXPECT_EQ(b.text(key), items[0].text);
                break;
            case T::integer:
                ASSERT_EQ(items.size(), 1u);
                EXPECT_EQ(items[0].kind, "int");
                EXPECT_EQ(std::to_string(b.integer(key)), items[0].text);
                break;
            case T::number:
                ASSERT_EQ(items.size(), 1u);
                EXPECT_EQ(b.number(key), py_number(items[0]));
                break;
            case T::boolean:
                ASSERT_EQ(items.size(), 1u);
                EXPECT_EQ(items[0].kind, "bool");
                EXPECT_EQ(b.boolean(key) ? "true" : "false", items[0].text);
                break;
            case T::numbers: {
                EXPECT_TRUE(list);
                std::vector<double> want;
                for (const auto& l : items) want.push_back(py_number(l));
                EXPECT_EQ(b.numbers(key), want);
                break;
            }
            case T::strings: {
                std::vector<std::string> want;
                for (const auto& l : items) want.push_back(l.text);
                EXPECT_EQ(b.strings(key), want);
                break;
            }
        }
    }
}

struct Form {
    const char* name;
    std::string text;
    std::vector<std::pair<std::string, std::string>> expect;  // key -> facecap's text form (entries())
};

std::vector<Form> forms() {
    return {
        {"block list at the key's indent",
         kCamera + kRest +
             "calibration:\n  kc:\n  - -0.3681\n  - 1.5805\n  fc:\n    - 1018.874\n    - 1120.137\n",
         {{"calibration.kc", "[-0.3681, 1.5805]"}, {"calibration.fc", "[1018.874, 1120.137]"}}},
        {"unquoted networks",
         kCamera + kRest + "control:\n  modbus:\n    allow: [127.0.0.0/8, 10.0.0.0/8]\n",
         {{"control.modbus.allow", "[127.0.0.0/8, 10.0.0.0/8]"}}},
        {"unquoted network list, block style",
         kCamera + kRest + "control:\n  modbus:\n    bind: 0.0.0.0\n    allow:\n    - 192.168.0.0/16\n",
         {{"control.modbus.allow", "[192.168.0.0/16]"}, {"control.modbus.bind", "0.0.0.0"}}},
        {"unquoted script with ': ' free colons",
         kCamera +
             "gpio:\n  backend: sim\n  sim:\n    script: start@frame:0, stop@end\nmodel:\n  path: /m.fcm\n",
         {{"gpio.sim.script", "start@frame:0, stop@end"}}},
        {"script folded over two lines",
         kCamera + "gpio:\n  backend: sim\n  sim:\n    script: start@frame:0,\n      stop@end\nmodel:\n  "
                   "path: /m.fcm\n",
         {{"gpio.sim.script", "start@frame:0, stop@end"}}},
        {"UTF-8 byte-order mark", "\xEF\xBB\xBF" + kCamera + kRest, {{"camera.width", "720"}}},
        {"CRLF line ends",
         [] {
             std::string s;
             for (char c : kCamera + kRest) s += c == '\n' ? std::string("\r\n") : std::string(1, c);
             return s;
         }(),
         {{"model.path", "/m.fcm"}}},
        {"anchor and alias",
         kCamera + kRest +
             "downstream:\n  udp:\n    enabled: true\n    host: &studio 192.168.1.10\n  modbus:\n    host: "
             "*studio\n",
         {{"downstream.modbus.host", "192.168.1.10"}, {"downstream.udp.host", "192.168.1.10"}}},
        {"merge key",
         kCamera + "gpio:\n  backend: gpiod\n  chip_lines: 58\n  button: &pin\n    line: 17\n    active_low: "
                   "false\n"
                   "  led:\n    <<: *pin\n    line: 27\nmodel:\n  path: /m.fcm\n",
         {{"gpio.led.line", "27"}, {"gpio.led.active_low", "false"}}},
        {"flow maps",
         "camera: {backend: sim, width: 720, height: 576, fps: 25, sim: {path: /frames}}\n"
         "gpio: {backend: sim}\nmodel: {path: /m.fcm}\n",
         {{"camera.fps", "25"}}},
        {"trailing comments",
         kCamera + kRest + "record:\n  frames: jpeg   # every frame\nunit:\n  id: rig-7 # name\n",
         {{"record.frames", "jpeg"}, {"unit.id", "rig-7"}}},
        {"quoting and block scalars",
         kCamera + kRest +
             "unit:\n  id: >-\n    rig\n    seven\ntracker:\n  init: 'it''s \"mean\"'\n"
             "downstream:\n  udp:\n    host: \"10.0.0.\\x31\"\n",
         {{"unit.id", "rig seven"}, {"tracker.init", "it's \"mean\""}, {"downstream.udp.host", "10.0.0.1"}}},
        {"YAML 1.1 integers and floats",
         "camera:\n  backend: sim\n  width: 0x2D0\n  height: 01100\n  fps: 2_5.0\n  buffers: +6\n  sim:\n"
         "    path: /frames\n"
         "model:\n  path: /m.fcm\ngpio:\n  backend: sim\n  button:\n    long_press_ms: 33:20\n"
         "    debounce_ms: 0\ntracker:\n"
         "  lost_residual: 1.5e+3\n  au_limit: .5\n",
         {{"camera.width", "720"},
          {"camera.height", "576"},
          {"camera.fps", "25"},
          {"camera.buffers", "6"},
          {"gpio.button.long_press_ms", "2000"},
          {"tracker.lost_residual", "1500"},
          {"tracker.au_limit", "0.5"}}},
        {"YAML 1.1 booleans",
         kCamera + kRest +
             "calibration:\n  enabled: Off\ndownstream:\n  udp:\n    enabled: NO\n"
             "  modbus:\n    enabled: off\n",
         {{"calibration.enabled", "false"}, {"downstream.udp.enabled", "false"}}},
        {"empty values and null",
         kCamera +
             "model:\n  path: /m.fcm\nunit:\n  id: ~\ngpio:\n  backend: sim\n  sim:\n    script:\nrecord:\n",
         {{"unit.id", ""}, {"gpio.sim.script", ""}}},
        {"explicit tags",
         kCamera + kRest + "unit:\n  id: !!str 0x10\ncontrol:\n  modbus:\n    port: !!int \"1503\"\n",
         {{"unit.id", "0x10"}, {"control.modbus.port", "1503"}}},
        {"directive and document markers",
         "%YAML 1.1\n---\n" + kCamera + kRest + "...\n",
         {{"camera.height", "576"}}},
        {"explicit key indicator", kCamera + kRest + "? unit\n: {id: rig-9}\n", {{"unit.id", "rig-9"}}},
    };
}

}  // namespace

TEST(BoardYaml, EveryFormReadsAsPyYamlReadsIt) {
    if (!have_pyyaml()) GTEST_SKIP() << "/usr/bin/python3 has no yaml module (toolchain/install-deps.sh)";
    const fs::path dir = temp_dir();
    int n = 0;
    for (const auto& form : forms()) {
        SCOPED_TRACE(form.name);
        const fs::path f = write(dir, "form" + std::to_string(n++) + ".yaml", form.text);
        try {
            // The gpiod form names lines; every other key is as the file gives it.
            const auto b = board::load_board(f, {}, kNoVariables);
            expect_same_as_pyyaml(f, b);
            std::map<std::string, std::string> entries;
            for (const auto& [k, v] : b.entries()) entries[k] = v;
            for (const auto& [k, v] : form.expect) EXPECT_EQ(entries[k], v) << k;
        } catch (const BoardError& e) {
            ADD_FAILURE() << e.what();
        }
    }
    EXPECT_GE(n, 18);
}

TEST(BoardYaml, OpenCvHeaderStillLoads) {
    const fs::path f =
        write(temp_dir(), "cv.yaml", "%YAML:1.0\n---\n" + kCamera + kRest + "unit:\n  id: x\n  bad: 1\n");
    try {
        board::load_board(f, {}, kNoVariables);
        FAIL();
    } catch (const BoardError& e) {
        // Line numbers count the header line.
        EXPECT_EQ(std::string(e.what()).substr(0, f.string().size() + 15), f.string() + ":16: unit.bad: ");
    }
    const fs::path g = write(temp_dir(), "cv2.yaml", "%YAML:1.0\n---\n" + kCamera + kRest);
    EXPECT_EQ(board::load_board(g, {}, kNoVariables).integer("camera.width"), 720);
}

// issue 22 defect 9: a key or section given twice was accepted silently (the last won).
TEST(BoardYaml, DuplicateKeysAndSectionsAreRefused) {
    auto refusal = [](const std::string& text) -> std::string {
        // With the OpenCV header, so that cv::FileStorage (the reader before yaml-cpp) read these files too.
        const fs::path f = write(temp_dir(), "d.yaml", "%YAML:1.0\n---\n" + text);
        try {
            board::load_board(f, {}, kNoVariables);
        } catch (const BoardError& e) {
            EXPECT_EQ(e.file(), f.string());
            return std::string(e.what()).substr(f.string().size());
        }
        return "accepted";
    };
    EXPECT_EQ(refusal(kCamera + kRest + "camera:\n  fps: 30\n"),
              ":14: camera: duplicate key (first at line 3); each key may appear once");
    EXPECT_EQ(refusal(kCamera + "  fps: 30\n" + kRest),
              ":10: camera.fps: duplicate key (first at line 7); each key may appear once");
    EXPECT_EQ(refusal(kCamera + kRest + "camera.fps: 30\n"),
              ":14: camera.fps: set twice (first at line 7); each key may appear once");
    EXPECT_EQ(refusal(kCamera + kRest + "unit: {id: a, id: b}\n"),
              ":14: unit.id: duplicate key (first at line 14); each key may appear once");
}

TEST(BoardYaml, ErrorsNameFileLineAndKey) {
    auto refusal = [](const std::string& text) -> std::string {
        const fs::path f = write(temp_dir(), "e.yaml", text);
        try {
            board::load_board(f, {}, kNoVariables);
        } catch (const BoardError& e) {
            return std::string(e.what()).substr(f.string().size());
        }
        return "accepted";
    };
    std::string fast = kCamera;
    fast.replace(fast.find("fps: 25"), 7, "fps: fast");
    EXPECT_EQ(refusal(fast + kRest), ":5: camera.fps: 'fast' is not allowed; expected a number in 0.1..1000");
    EXPECT_EQ(refusal(kCamera + kRest + "camera2: [\n").substr(0, 21), ":13: YAML parse error");
    EXPECT_EQ(refusal(kCamera + kRest + "---\nunit: {}\n"),
              ":13: holds 2 YAML documents; a board file is one");
    EXPECT_EQ(refusal(""), ": is empty; a board file is a map of sections");
    // A stray ',' made yaml-cpp 0.7's LoadAll loop, allocating until memory ran out (found by fuzz_board,
    // input tests/fuzz/corpus/fuzz_board/stray_comma.yaml): now a parse error naming line and column.
    EXPECT_EQ(refusal(","), ":1: YAML parse error: unexpected token (column 1)");
    EXPECT_EQ(refusal("# board\n  , in the head\n"), ":2: YAML parse error: unexpected token (column 3)");
    EXPECT_EQ(refusal(kCamera + kRest + "---\n,\n"), ":13: YAML parse error: unexpected token (column 1)");
    EXPECT_EQ(refusal(kCamera + kRest + "unit:\n  id: !!binary aGk=\n"),
              ":13: unit.id: the tag 'tag:yaml.org,2002:binary' is not supported in a board file");
    // Aliases that loop or explode stop with an error instead of a hang or a crash.
    const std::string loop = refusal(kCamera + kRest + "unit: &u\n  id: *u\n");
    EXPECT_TRUE(loop.find("nested more than 64 levels") != std::string::npos ||
                loop.find("expected text, found a map") != std::string::npos)
        << loop;
    std::string laughs = kCamera + kRest + "x0: &a0 [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]\n";
    for (int i = 1; i < 9; ++i) {
        const std::string prev = "*a" + std::to_string(i - 1);
        std::string line = "x";
        line.append(std::to_string(i)).append(": &a").append(std::to_string(i)).append(" [").append(prev);
        for (int k = 1; k < 10; ++k) line.append(", ").append(prev);
        laughs.append(line).append("]\n");
    }
    EXPECT_NE(refusal(laughs).find("more than 10000 values"), std::string::npos);
}
