// `facecap export --session DIR --format csv-blendshapes|gsa|json --out PATH`: a take recorded by facecapd in
// the forms animation tools read (docs/export.md): a blendshape CSV with timecode (Live Link Face's take CSV
// as the model), GSA parameter files per frame, or JSON with the take's schema.
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "facecap/session/rows_file.hpp"
#include "facecap/timecode.hpp"
#include "facecap/tracker/blendshapes.hpp"
#include "facecap/tracker/enrol.hpp"
#include "facecap/tracker/gsa.hpp"
#include "session_input.hpp"

namespace facecap::tools {
namespace fs = std::filesystem;
namespace ft = facecap::tracker;

namespace {

constexpr double kPi = 3.14159265358979323846;

struct Options {
    std::string session, format, out, model, calibration, rate;
    bool uncalibrated = false;
};

// One exported frame: the row with non-finite values replaced by the last tracked ones (held), its
// timecode and its blendshapes.
struct Frame {
    const session::FrameRow* row = nullptr;
    double pose[6] = {0, 0, 0, 0, 0, 0};  // rx, ry, rz (degrees), scale, tx, ty
    std::vector<float> au, blend;
    bool held = false;  // values repeat an earlier frame's (dropped or never tracked)
    TimecodeStamp tc;
};

struct Take {
    fs::path dir;
    session::internal::YamlNode manifest;
    std::vector<std::string> au_names;
    std::vector<session::FrameRow> rows;
    TimecodeRate rate;
    std::string rate_source, calibration_source;
    std::int64_t offset_ns = 0;
    ft::BlendCalibration calibration;
    std::vector<Frame> frames;
    std::uint64_t repeated = 0, skipped = 0, held = 0;
};

std::string board_value(const session::internal::YamlNode& manifest, const std::string& key) {
    const auto* board = manifest.find("board_config");
    return board ? board->get(key) : std::string();
}

// --rate, else the board's timecode.rate, else (auto or absent) the camera's fps when it is a timecode rate,
// else 25: the unit's own rule (board key timecode.rate). The board's timecode.offset_ms as the unit applied
// it.
void resolve_rate(const Options& o, Take& t) {
    std::string name = o.rate, source = "--rate";
    if (name.empty()) {
        name = board_value(t.manifest, "timecode.rate"), source = "the board's timecode.rate";
        if (name.empty() || name == "auto") {
            name = board_value(t.manifest, "camera.fps"), source = "the camera's fps";
            if (!parse_timecode_rate(name)) name = "25", source = "the default, 25";
        }
    }
    auto rate = parse_timecode_rate(name);
    if (!rate)
        throw std::runtime_error((t.dir / "manifest.yaml").string() + ": no timecode rate (" + source + ": " +
                                 rate.error() + "); give one with --rate");
    t.rate = *rate;
    t.rate_source = source;
    const std::string offset = board_value(t.manifest, "timecode.offset_ms");
    if (!offset.empty()) t.offset_ns = std::stoll(offset) * 1'000'000;
}

void resolve_calibration(const Options& o, Take& t) {
    if (o.uncalibrated) {
        t.calibration_source = "uncalibrated (--uncalibrated)";
        return;
    }
    fs::path file = o.calibration;
    if (file.empty()) {
        const fs::path beside = ft::blend_calibration_path(session_model_path(t.dir, o.model));
        if (!fs::exists(beside)) {
            t.calibration_source = "uncalibrated (no " + beside.string() + ")";
            return;
        }
        file = beside;
    }
    t.calibration = ft::load_blend_calibration(file);
    t.calibration_source = file.string();
}

bool finite_row(const session::FrameRow& r) {
    if (!std::isfinite(r.rx) || !std::isfinite(r.ry) || !std::isfinite(r.rz) || !std::isfinite(r.scale) ||
        !std::isfinite(r.tx) || !std::isfinite(r.ty))
        return false;
    for (float a : r.au)
        if (!std::isfinite(a)) return false;
    return true;
}

void build_frames(Take& t) {
    const ft::BlendshapeMapper mapper(t.au_names, t.calibration);
    TimecodeStamper stamper(t.rate, t.offset_ns);
    Frame last;
    last.au.assign(t.au_names.size(), 0.0f);
    for (const session::FrameRow& r : t.rows) {
        Frame f = last;
        f.row = &r;
        f.held = !(finite_row(r) && r.au.size() == t.au_names.size() && r.state != FrameState::NotTracked);
        if (!f.held) {
            const double p[6] = {r.rx, r.ry, r.rz, r.scale, r.tx, r.ty};
            std::copy(std::begin(p), std::end(p), f.pose);
            f.au = r.au;
        }
        f.blend.assign(mapper.size(), 0.0f);
        mapper.map(f.au, f.blend);
        f.tc = stamper.stamp(r.seq, r.real_ns);
        t.repeated += f.tc.flag == TimecodeFlag::Repeated;
        t.skipped += f.tc.flag == TimecodeFlag::Skipped;
        t.held += f.held;
        last = f;
        t.frames.push_back(std::move(f));
    }
}

Take read_take(const Options& o) {
    Take t;
    t.dir = o.session;
    t.manifest = read_session_manifest(t.dir).root;
    session::RowsScan scan;
    t.rows = session::read_rows_file(t.dir / "frames.csv", &scan);
    if (!scan.file_found) throw std::runtime_error((t.dir / "frames.csv").string() + ": not found");
    if (t.rows.empty()) throw std::runtime_error((t.dir / "frames.csv").string() + ": no complete row");
    t.au_names = scan.au_names;
    resolve_rate(o, t);
    resolve_calibration(o, t);
    build_frames(t);
    return t;
}

std::string num(double v) {
    char buf[32];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    return std::string(buf, r.ptr);
}
std::string num(float v) {
    char buf[32];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    return std::string(buf, r.ptr);
}

// Live Link Face capitalises ARKit's names: eyeBlinkLeft -> EyeBlinkLeft.
std::string csv_name(std::string_view arkit) {
    std::string s(arkit);
    if (!s.empty()) s[0] = static_cast<char>(s[0] - 'a' + 'A');
    return s;
}

constexpr const char* kPoseColumns[] = {"HeadYaw",     "HeadPitch",     "HeadRoll",
                                        "LeftEyeYaw",  "LeftEyePitch",  "LeftEyeRoll",
                                        "RightEyeYaw", "RightEyePitch", "RightEyeRoll"};

void write_csv(const Take& t, const fs::path& out) {
    const auto arkit = ft::arkit_blendshape_names();
    const ft::BlendshapeMapper mapper(t.au_names, t.calibration);
    std::vector<int> column_of(arkit.size(), -1);  // ARKit index -> mapper output, -1 when not driven
    for (std::size_t i = 0; i < arkit.size(); ++i)
        for (std::size_t m = 0; m < mapper.size(); ++m)
            if (mapper.names()[m] == arkit[i]) column_of[i] = static_cast<int>(m);
    std::string s = "Timecode,BlendShapeCount";
    // Appends are made one piece at a time (GCC 12's -O3 -Wrestrict misreads "," + std::string temporaries).
    for (std::string_view n : arkit) s.append(",").append(csv_name(n));
    for (const char* n : kPoseColumns) s.append(",").append(n);
    s += ",Seq,State,TimecodeFlag\n";
    const std::size_t count = arkit.size() + std::size(kPoseColumns);
    for (const Frame& f : t.frames) {
        s.append(to_string(f.tc.tc)).append(",").append(std::to_string(count));
        for (int c : column_of)
            s.append(",").append(c < 0 ? std::string("0") : num(f.blend[static_cast<std::size_t>(c)]));
        // Head rotation in radians: yaw = ry, pitch = rx, roll = rz (docs/export.md); the eyes are not
        // tracked.
        for (double deg : {f.pose[1], f.pose[0], f.pose[2]}) s.append(",").append(num(deg * kPi / 180.0));
        s += ",0,0,0,0,0,0";
        s.append(",")
            .append(std::to_string(f.row->seq))
            .append(",")
            .append(to_string(f.row->state))
            .append(",");
        s.append(f.held ? "held" : to_string(f.tc.flag));
        if (f.held && f.tc.flag != TimecodeFlag::Ok) s.append("+").append(to_string(f.tc.flag));
        s += "\n";
    }
    std::ofstream file(out, std::ios::binary | std::ios::trunc);
    file << s;
    file.flush();
    if (!file) throw std::runtime_error(out.string() + ": cannot write");
}

nlohmann::ordered_json schema_json(const Take& t, const ft::BlendshapeMapper& mapper) {
    nlohmann::ordered_json fields = nlohmann::ordered_json::array();
    const auto field = [&](const char* name, const char* type, const char* unit, const char* meaning) {
        fields.push_back({{"name", name}, {"type", type}, {"unit", unit}, {"meaning", meaning}});
    };
    field("seq", "u64", "frames", "camera frame sequence number");
    field("timecode", "string", "SMPTE", "HH:MM:SS:FF (';' before FF at drop-frame rates)");
    field("timecode_flag", "string", "", "ok | repeated | skipped against the seq step");
    field("state", "string", "", "tracking | lost | recovering | dropped | not_tracked");
    field("held", "bool", "", "values repeat the last tracked frame's (the row had none)");
    field("mono_ns", "i64", "ns", "capture time, CLOCK_MONOTONIC");
    field("real_ns", "i64", "ns", "capture time, CLOCK_REALTIME");
    field("pose", "f64[6]", "deg,deg,deg,px/unit,px,px", "rx ry rz scale tx ty (docs/model.md conventions)");
    field("au", "f32[]", "model units", "the au_names' values");
    field("blendshapes", "f32[]", "0..1", "the blendshape_names' values");
    field("residual", "f32", "", "tracker residual after the last iteration");
    field("iterations", "u16", "", "tracker iterations on this frame");
    nlohmann::ordered_json model = {{"path", t.manifest.get("model")}};
    if (const auto* info = t.manifest.find("model_info"))
        model = {{"name", info->get("name")}, {"path", info->get("path")}, {"crc32", info->get("crc32")}};
    return {{"version", 1},
            {"session_id", t.manifest.get("session_id")},
            {"model", model},
            {"au_names", t.au_names},
            {"blendshape_names", mapper.names()},
            {"blendshape_drivers", mapper.drivers()},
            {"calibration", t.calibration_source},
            {"timecode_rate", to_string(t.rate)},
            {"drop_frame", t.rate.drop_frame},
            {"fields", fields}};
}

void write_json(const Take& t, const fs::path& out) {
    const ft::BlendshapeMapper mapper(t.au_names, t.calibration);
    nlohmann::ordered_json frames = nlohmann::ordered_json::array();
    for (const Frame& f : t.frames) {
        const session::FrameRow& r = *f.row;
        frames.push_back(
            {{"seq", r.seq},
             {"timecode", to_string(f.tc.tc)},
             {"timecode_flag", to_string(f.tc.flag)},
             {"state", to_string(r.state)},
             {"held", f.held},
             {"mono_ns", r.mono_ns},
             {"real_ns", r.real_ns},
             {"pose", f.pose},
             {"au", f.au},
             {"blendshapes", f.blend},
             {"residual", std::isfinite(r.residual) ? nlohmann::ordered_json(r.residual) : nullptr},
             {"iterations", r.iterations}});
    }
    const nlohmann::ordered_json doc = {{"format", "facecap-take"},
                                        {"schema", schema_json(t, mapper)},
                                        {"counts",
                                         {{"frames", t.frames.size()},
                                          {"held", t.held},
                                          {"timecode_repeated", t.repeated},
                                          {"timecode_skipped", t.skipped}}},
                                        {"frames", frames}};
    std::ofstream file(out, std::ios::binary | std::ios::trunc);
    file << doc.dump(1) << "\n";
    file.flush();
    if (!file) throw std::runtime_error(out.string() + ": cannot write");
}

// One GSA file per frame with its own parameters (held frames have none and are left out).
std::size_t write_gsa_files(const Options& o, const Take& t) {
    const ft::ModelBundle bundle = session_bundle(t.dir, o.model);
    fs::create_directories(o.out);
    std::size_t written = 0;
    for (const Frame& f : t.frames) {
        if (f.held) continue;
        ft::FaceParams p;
        p.pose = {f.pose[0], f.pose[1], f.pose[2], f.pose[3], f.pose[4], f.pose[5]};
        p.alpha.assign(f.au.begin(), f.au.end());
        const std::string stem = f.row->stem.empty() ? "seq_" + std::to_string(f.row->seq) : f.row->stem;
        ft::write_gsa(fs::path(o.out) / (stem + ".gsa"), ft::fit_to_gsa(bundle, p));
        ++written;
    }
    return written;
}

int run(const Options& o) {
    const Take t = read_take(o);
    std::size_t written = t.frames.size();
    if (o.format == "csv-blendshapes") {
        write_csv(t, o.out);
    } else if (o.format == "json") {
        write_json(t, o.out);
    } else {
        written = write_gsa_files(o, t);
    }
    std::printf(
        "export: %zu frames to %s (%s), %llu held; timecode %s (%s), %llu repeated, %llu skipped; "
        "blendshapes %s\n",
        written, o.out.c_str(), o.format.c_str(), static_cast<unsigned long long>(t.held),
        to_string(t.rate).c_str(), t.rate_source.c_str(), static_cast<unsigned long long>(t.repeated),
        static_cast<unsigned long long>(t.skipped), t.calibration_source.c_str());
    return 0;
}

}  // namespace

void register_export(CLI::App& app, std::function<int()>& action) {
    auto o = std::make_shared<Options>();
    auto* c = app.add_subcommand("export", "Export a facecapd session for animation tools (docs/export.md)");
    c->add_option("--session", o->session, "session folder recorded by facecapd")->required();
    c->add_option("--format", o->format, "csv-blendshapes | gsa | json")
        ->required()
        ->check(CLI::IsMember({"csv-blendshapes", "gsa", "json"}));
    c->add_option("--out", o->out, "the file to write (csv-blendshapes, json) or the folder (gsa)")
        ->required();
    c->add_option("--model", o->model, "the bundle, instead of the manifest's model");
    auto* cal =
        c->add_option("--calibration", o->calibration,
                      "blendshape calibration file (default: the model's NAME.blend beside it, if any)");
    c->add_flag("--uncalibrated", o->uncalibrated, "ignore any calibration: neutral 0, one model unit = 1")
        ->excludes(cal);
    c->add_option(
        "--rate", o->rate,
        "timecode rate 24|25|30|50|60|29.97|59.94 (default: the board's timecode.rate, else camera.fps)");
    c->callback([o, &action] { action = [o] { return run(*o); }; });
}

}  // namespace facecap::tools
