// A take facecapd recorded, as the host tools read it (replay, studio).
#include "recorded_take.hpp"

#include <algorithm>
#include <charconv>
#include <cstdio>
#include <fstream>
#include <regex>

#include "session_input.hpp"

namespace facecap::tools {
namespace fs = std::filesystem;
namespace si = facecap::session::internal;

namespace {

daemon::ManifestValues map_values(const si::YamlNode* n) {
    daemon::ManifestValues v;
    if (n && n->kind == si::YamlNode::Kind::Map)
        for (const auto& [k, node] : n->map) v.emplace_back(k, node.value);
    return v;
}

std::vector<std::uint64_t> read_index(const fs::path& file) {
    std::ifstream in(file, std::ios::binary);
    if (!in) throw std::runtime_error(file.string() + ": cannot read the frame index");
    std::vector<std::uint64_t> seqs;
    std::string line;
    std::getline(in, line);  // header
    while (std::getline(in, line) && !in.eof()) {
        const std::size_t a = line.find(','), b = line.find(',', a + 1);
        std::uint64_t seq = 0;
        const auto r = std::from_chars(line.data() + a + 1, line.data() + b, seq);
        if (a == std::string::npos || b == std::string::npos || r.ec != std::errc()) break;  // cut or damaged
        seqs.push_back(seq);
    }
    return seqs;
}

}  // namespace

std::string value_of(const daemon::ManifestValues& v, const std::string& key) {
    for (const auto& [k, x] : v)
        if (k == key) return x;
    return {};
}

Manifest read_manifest(const fs::path& dir) {
    Manifest m;
    m.file = dir / "manifest.yaml";
    si::YamlParse p = read_session_manifest(dir);
    if (!p.complete) throw std::runtime_error(m.file.string() + ": incomplete manifest (" + p.problem + ")");
    m.root = std::move(p.root);
    m.id = m.root.get("session_id");
    if (m.root.get("kind", "track") == "training")
        throw std::runtime_error(m.file.string() +
                                 ": a training take (not tracked on the unit): nothing to replay or review");
    m.frames_file = m.root.get("frames_file");
    if (m.frames_file.empty())
        throw std::runtime_error(
            m.file.string() + ": the take was recorded without its frames (record.frames: none); " +
            "record takes to replay or review with record.frames: y4m in the board file (or " +
            "--set record.frames=y4m)");
    m.tracker = map_values(m.root.find("tracker"));
    m.index_file = value_of(map_values(m.root.find("recording")), "index_file");
    m.model = m.root.get("model");
    m.model_info = map_values(m.root.find("model_info"));
    return m;
}

std::unique_ptr<tracker::ModelBundle> load_session_model(const std::string& model_override,
                                                         const Manifest& m) {
    return std::make_unique<tracker::ModelBundle>(session_bundle(m.file.parent_path(), model_override));
}

RecordedFrames::RecordedFrames(const fs::path& dir, const Manifest& m,
                               const std::vector<session::FrameRow>& rows)
    : path_(dir / m.frames_file) {
    if (m.frames_file.ends_with(".y4m")) {
        y4m_.emplace(path_);
        if (!m.index_file.empty()) {
            seqs_ = read_index(dir / m.index_file);
        } else {  // no index: the frames of the rows that were tracked, in order
            note_ = "no frame index: frame k is taken to be the k-th row that is not dropped";
            for (const auto& r : rows)
                if (r.state != session::FrameState::Dropped) seqs_.push_back(r.seq);
        }
    } else {
        const std::regex name("([0-9]+)\\.jpg");
        for (const auto& e : fs::directory_iterator(path_)) {
            std::smatch mt;
            const std::string n = e.path().filename().string();
            if (std::regex_match(n, mt, name)) seqs_.push_back(std::stoull(mt[1]));
        }
        std::sort(seqs_.begin(), seqs_.end());
        note_ = "JPEG frames are lossy: the unit tracked the frames before compression, so they differ";
    }
    if (!std::is_sorted(seqs_.begin(), seqs_.end()))
        throw std::runtime_error(path_.string() + ": frame sequence numbers are not increasing");
}

bool RecordedFrames::next(std::uint64_t seq, cv::Mat& luma) {
    if (y4m_) return y4m_->read(luma);
    char name[32];
    std::snprintf(name, sizeof name, "%08llu.jpg", static_cast<unsigned long long>(seq));
    luma = hal::read_luma(path_ / name);
    return true;
}

}  // namespace facecap::tools
