// Image sequences for the host tools.
#include "sequence.hpp"

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <map>
#include <set>
#include <stdexcept>

#include "facecap/hal/image_io.hpp"
#include "facecap/tracker/landmark_check.hpp"
#include "png_io.hpp"
#include "video_io.hpp"

namespace facecap::tools {
namespace fs = std::filesystem;

namespace {
bool is_image_ext(const std::string& e) {
    return e == ".jpg" || e == ".jpeg" || e == ".pgm" || e == ".ppm" || e == ".png";
}
bool is_landmark_ext(const std::string& e) { return e == ".pts" || e == ".asf"; }

std::string lower(std::string s) {
    for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return s;
}

// Stems CLIP_00000 ... for the `n` frames of a Y4M or video file CLIP.ext, with landmarks from points/ beside it.
std::vector<SequenceItem> container_items(const fs::path& path, long n) {
    const std::string base = path.stem().string();
    const fs::path pts_dir = path.parent_path() / "points";
    const bool has_points = fs::is_directory(pts_dir);
    std::vector<SequenceItem> all;
    for (int i = 0; i < n; ++i) {
        char buf[32];
        std::snprintf(buf, sizeof buf, "_%05d", i);
        SequenceItem it;
        it.stem = base + buf;
        it.frame_index = i;
        for (const char* ext : {".pts", ".asf"})
            if (has_points && fs::is_regular_file(pts_dir / (it.stem + ext))) it.landmarks = pts_dir / (it.stem + ext);
        all.push_back(it);
    }
    return all;
}

int parse_int(const std::string& s, const std::string& spec) {
    std::size_t used = 0;
    int v = 0;
    try {
        v = std::stoi(s, &used);
    } catch (const std::exception&) {
        used = 0;
    }
    if (used != s.size() || s.empty()) throw std::invalid_argument("bad --frames '" + spec + "': '" + s + "' is not an integer");
    return v;
}
}  // namespace

FrameSelection parse_frames(const std::string& spec) {
    FrameSelection f;
    std::vector<std::string> parts;
    std::size_t pos = 0;
    while (true) {
        const std::size_t c = spec.find(':', pos);
        parts.push_back(spec.substr(pos, c == std::string::npos ? std::string::npos : c - pos));
        if (c == std::string::npos) break;
        pos = c + 1;
    }
    if (parts.size() > 3) throw std::invalid_argument("bad --frames '" + spec + "': expected START:STOP:STEP");
    if (parts.size() == 1) {
        f.start = parse_int(parts[0], spec);
        f.stop = f.start + 1;
        return f;
    }
    if (!parts[0].empty()) f.start = parse_int(parts[0], spec);
    if (!parts[1].empty()) f.stop = parse_int(parts[1], spec);
    if (parts.size() == 3 && !parts[2].empty()) f.step = parse_int(parts[2], spec);
    if (f.start < 0 || f.step <= 0 || (f.stop >= 0 && f.stop < f.start))
        throw std::invalid_argument("bad --frames '" + spec + "': need 0 <= START <= STOP and STEP > 0");
    return f;
}

std::vector<std::pair<std::string, int>> read_stem_list(const fs::path& list_file) {
    std::ifstream f(list_file);
    if (!f) throw std::runtime_error(list_file.string() + ": cannot open the list file");
    std::vector<std::pair<std::string, int>> stems;
    std::string line;
    for (int n = 1; std::getline(f, line); ++n) {
        while (!line.empty() && std::isspace(static_cast<unsigned char>(line.back()))) line.pop_back();
        if (!line.empty() && line[0] != '#') stems.emplace_back(line, n);
    }
    return stems;
}

std::string person_of(const std::string& stem) {
    const std::size_t p = stem.find_first_of("-_");
    return p == std::string::npos ? stem : stem.substr(0, p);
}

Sequence Sequence::open(const fs::path& path, const FrameSelection& frames, const std::optional<fs::path>& list_file) {
    Sequence seq;
    seq.path_ = path;
    std::vector<SequenceItem> all;
    if (fs::is_regular_file(path) && lower(path.extension().string()) == ".y4m") {
        seq.kind_ = Kind::Y4m;
        hal::Y4mReader reader(path);
        seq.fps_num_ = reader.header().fps_num;
        seq.fps_den_ = reader.header().fps_den;
        cv::Mat scratch;
        long n = 0;
        while (reader.read(scratch)) ++n;
        all = container_items(path, n);
        if (!reader.cut().empty())
            std::fprintf(stderr, "facecap: %s: %s; keeping the %zu complete frames before it\n", path.c_str(),
                         reader.cut().c_str(), all.size());
    } else if (fs::is_regular_file(path) && is_video_file(path)) {
        if (!video_supported()) throw std::runtime_error(video_unsupported_message(path));
        seq.kind_ = Kind::Video;
        try {
            const VideoReader reader(path);
            seq.fps_num_ = reader.fps_num();
            seq.fps_den_ = reader.fps_den();
            all = container_items(path, static_cast<long>(VideoReader::count_frames(path)));
        } catch (const hal::ImageError& e) {
            throw std::runtime_error(e.what());
        }
    } else if (fs::is_directory(path)) {
        const bool split = fs::is_directory(path / "images");
        const fs::path img_dir = split ? path / "images" : path;
        const fs::path pts_dir = split ? path / "points" : path;
        std::map<std::string, SequenceItem> by_stem;
        for (const auto& e : fs::directory_iterator(img_dir)) {
            if (!e.is_regular_file() || !is_image_ext(lower(e.path().extension().string()))) continue;
            SequenceItem& it = by_stem[e.path().stem().string()];
            it.stem = e.path().stem().string();
            it.image = e.path();
        }
        if (fs::is_directory(pts_dir)) {
            for (const auto& e : fs::directory_iterator(pts_dir)) {
                if (!e.is_regular_file() || !is_landmark_ext(lower(e.path().extension().string()))) continue;
                auto it = by_stem.find(e.path().stem().string());
                if (it != by_stem.end()) it->second.landmarks = e.path();
            }
        }
        for (auto& [stem, it] : by_stem) {
            if (!png_supported() && lower(it.image.extension().string()) == ".png")
                throw std::runtime_error(it.image.string() +
                                         ": PNG frames need libspng, and this facecap is built without it (a host "
                                         "build with libspng-dev has it)");
            all.push_back(std::move(it));
        }
    } else {
        throw std::runtime_error(path.string() + ": not a sequence directory, .y4m or video file (.mp4 .mov .mkv ...)");
    }
    if (all.empty()) throw std::runtime_error(path.string() + ": no frames found");

    if (list_file) {
        std::map<std::string, std::size_t> index;
        for (std::size_t i = 0; i < all.size(); ++i) index[all[i].stem] = i;
        for (const auto& [stem, n] : read_stem_list(*list_file)) {
            auto it = index.find(stem);
            if (it == index.end())
                throw std::runtime_error(list_file->string() + ":" + std::to_string(n) +
                                         ": no frame with stem '" + stem + "' in " + path.string());
            seq.items_.push_back(all[it->second]);
        }
    } else {
        const int stop = frames.stop < 0 ? static_cast<int>(all.size()) : std::min<int>(frames.stop, static_cast<int>(all.size()));
        for (int i = frames.start; i < stop; i += frames.step) seq.items_.push_back(all[static_cast<std::size_t>(i)]);
    }
    if (seq.items_.empty()) throw std::runtime_error(path.string() + ": the frame selection is empty");
    return seq;
}

cv::Mat Sequence::load_video_frame(int index) const {
    // Sequential access is the common case: keep the decoder open and only start again when going back.
    if (!video_reader_ || video_reader_->frames_read() > index) video_reader_ = std::make_shared<VideoReader>(path_);
    cv::Mat out;
    while (video_reader_->frames_read() <= index) {
        const std::int64_t k = video_reader_->frames_read();
        try {
            if (!video_reader_->read(out))
                throw hal::ImageError(path_.string(), "frame " + std::to_string(index) + " missing (the video ends after " +
                                                          std::to_string(k) + " frames)");
        } catch (const hal::ImageError&) {
            if (k == index || video_reader_->frames_read() == k) throw;  // this frame's error, or no progress
        }
    }
    return out.clone();
}

cv::Mat Sequence::load_image(const SequenceItem& item) const {
    if (kind_ == Kind::Video) return load_video_frame(item.frame_index);
    if (kind_ == Kind::Y4m) {
        // Sequential access is the common case: keep the reader open and only rewind when going back.
        if (!y4m_reader_) y4m_reader_ = std::make_shared<hal::Y4mReader>(path_);
        if (static_cast<int>(y4m_reader_->frames_read()) > item.frame_index) y4m_reader_->rewind();
        cv::Mat out;
        while (static_cast<int>(y4m_reader_->frames_read()) <= item.frame_index)
            if (!y4m_reader_->read(out))
                throw hal::ImageError(path_.string(), "frame " + std::to_string(item.frame_index) + " missing");
        return out.clone();
    }
    if (lower(item.image.extension().string()) == ".png") return read_png_luma(item.image);
    return hal::read_luma(item.image);
}

tracker::Landmarks Sequence::load_landmarks(const SequenceItem& item, std::optional<tracker::Markup> markup,
                                            const cv::Size& size) const {
    if (!item.landmarks) throw std::runtime_error(item.stem + ": no landmark file (.pts/.asf) next to the image");
    const std::string ext = lower(item.landmarks->extension().string());
    tracker::Landmarks lm = ext == ".asf" ? tracker::read_asf(*item.landmarks, size.width, size.height)
                                          : tracker::read_pts(*item.landmarks, markup.value_or(tracker::Markup::Fgnet68));
    tracker::check_landmarks(lm, item.landmarks->string(), size.width, size.height);
    return lm;
}

}  // namespace facecap::tools
