// Y4M (YUV4MPEG2) stream reader and writer: luma planes in, mono or 4:2:0 with neutral chroma out.
#include <sys/types.h>

#include <algorithm>

#include <cerrno>
#include <charconv>
#include <cstring>
#include <sstream>

#include "facecap/hal/image_io.hpp"

namespace facecap::hal {
namespace {

constexpr std::size_t kMaxLine = 4096;

struct Chroma {
    const char* prefix;  // colourspace name without a bit-depth suffix
    int planes;          // chroma planes (0 for mono, 3 for 444alpha incl. alpha)
    int div_x;           // horizontal subsampling
    int div_y;           // vertical subsampling
};

constexpr Chroma kChromas[] = {
    {"mono", 0, 1, 1}, {"420jpeg", 2, 2, 2}, {"420paldv", 2, 2, 2}, {"420mpeg2", 2, 2, 2}, {"420", 2, 2, 2},
    {"411", 2, 4, 1},  {"422", 2, 2, 1},     {"444alpha", 3, 1, 1}, {"444", 2, 1, 1},
};

const Chroma* find_chroma(const std::string& colorspace, int& depth) {
    for (const Chroma& c : kChromas) {
        const std::size_t n = std::strlen(c.prefix);
        if (colorspace.compare(0, n, c.prefix) != 0) continue;
        std::string rest = colorspace.substr(n);
        if (rest.empty()) {
            depth = 8;
            return &c;
        }
        // High bit depth: "mono16", "420p10", "444p12" ...
        if (rest[0] == 'p') rest.erase(0, 1);
        int d = 0;
        auto [ptr, ec] = std::from_chars(rest.data(), rest.data() + rest.size(), d);
        if (ec == std::errc() && ptr == rest.data() + rest.size() && d >= 8 && d <= 16) {
            depth = d;
            return &c;
        }
    }
    return nullptr;
}

bool parse_ratio(const std::string& v, int& num, int& den) {
    const auto colon = v.find(':');
    if (colon == std::string::npos) return false;
    auto r1 = std::from_chars(v.data(), v.data() + colon, num);
    auto r2 = std::from_chars(v.data() + colon + 1, v.data() + v.size(), den);
    return r1.ec == std::errc() && r1.ptr == v.data() + colon && r2.ec == std::errc() &&
           r2.ptr == v.data() + v.size();
}

// Reads up to and excluding '\n'; false at EOF before any byte. Throws when longer than kMaxLine. At EOF
// after some bytes: false with `cut` set when given, else throws.
bool read_line(std::FILE* f, std::string& line, const std::string& name, const char* what, std::string* cut = nullptr) {
    line.clear();
    int c = 0;
    while ((c = std::fgetc(f)) != EOF && c != '\n') {
        line += static_cast<char>(c);
        if (line.size() > kMaxLine)
            throw ImageError(name, std::string(what) + " line too long (not a Y4M file?)");
    }
    if (c == EOF && line.empty()) return false;
    if (c == EOF && cut) {
        *cut = std::string(what) + " line has no newline";
        return false;
    }
    if (c == EOF) throw ImageError(name, std::string("truncated Y4M: ") + what + " line has no newline");
    return true;
}

}  // namespace

std::size_t Y4mHeader::luma_bytes() const {
    return static_cast<std::size_t>(width) * static_cast<std::size_t>(height) * (bit_depth > 8 ? 2 : 1);
}

std::size_t Y4mHeader::frame_bytes() const {
    int depth = 8;
    const Chroma* c = find_chroma(colorspace, depth);
    const std::size_t bps = bit_depth > 8 ? 2 : 1;
    std::size_t chroma = 0;
    if (c && c->planes > 0) {
        const std::size_t cw = static_cast<std::size_t>((width + c->div_x - 1) / c->div_x);
        const std::size_t ch = static_cast<std::size_t>((height + c->div_y - 1) / c->div_y);
        // 444alpha: two chroma planes plus a full-size alpha plane.
        chroma = c->planes == 3 ? 3 * static_cast<std::size_t>(width) * height : 2 * cw * ch;
    }
    return luma_bytes() + chroma * bps;
}

Y4mHeader parse_y4m_header(const std::string& line, const std::string& name) {
    std::istringstream in(line);
    std::string magic;
    in >> magic;
    if (magic != "YUV4MPEG2") throw ImageError(name, "not a Y4M stream (no YUV4MPEG2 signature)");
    Y4mHeader h;
    bool have_w = false, have_h = false;
    std::string tok;
    while (in >> tok) {
        const char tag = tok[0];
        const std::string v = tok.substr(1);
        auto bad = [&](const std::string& why) {
            return ImageError(name, "bad Y4M header tag '" + tok + "': " + why);
        };
        switch (tag) {
            case 'W':
            case 'H': {
                int n = 0;
                auto [p, ec] = std::from_chars(v.data(), v.data() + v.size(), n);
                if (ec != std::errc() || p != v.data() + v.size() || n <= 0 || n > 65536)
                    throw bad("need a positive size");
                (tag == 'W' ? h.width : h.height) = n;
                (tag == 'W' ? have_w : have_h) = true;
                break;
            }
            case 'F':
                if (!parse_ratio(v, h.fps_num, h.fps_den) || h.fps_num <= 0 || h.fps_den <= 0)
                    throw bad("frame rate must be num:den with both positive");
                break;
            case 'A':
                if (!parse_ratio(v, h.aspect_num, h.aspect_den) || h.aspect_num < 0 || h.aspect_den < 0)
                    throw bad("aspect must be num:den");
                break;
            case 'I':
                if (v != "p" && v != "?") throw bad("only progressive (Ip) streams are supported");
                break;
            case 'C': {
                int depth = 8;
                if (!find_chroma(v, depth))
                    throw bad(
                        "unknown colourspace; known: mono, 420jpeg, 420paldv, 420mpeg2, 420, 411, 422, 444, "
                        "444alpha, with optional bit depth (mono16, 420p10, ...)");
                h.colorspace = v;
                h.bit_depth = depth;
                break;
            }
            case 'X':  // comment / extension
                break;
            default:
                throw bad("unknown tag");
        }
    }
    if (!have_w || !have_h) throw ImageError(name, "Y4M header lacks the W or H tag");
    if (static_cast<std::size_t>(h.width) * static_cast<std::size_t>(h.height) > kMaxImagePixels)
        throw ImageError(name, "Y4M frame size out of range");
    return h;
}

// ---- Reader --------------------------------------------------------------------------------------

Y4mReader::Y4mReader(const std::filesystem::path& file) : path_(file) {
    std::error_code ec;
    if (!std::filesystem::exists(file, ec)) throw ImageError(file.string(), "file not found");
    if (std::filesystem::is_directory(file, ec))
        throw ImageError(file.string(), "is a directory, not a Y4M file");
    file_ = std::fopen(file.c_str(), "rb");
    if (!file_) throw ImageError(file.string(), std::string("cannot open: ") + std::strerror(errno));
    try {
        std::string line;
        if (!read_line(file_, line, path_.string(), "header")) throw ImageError(file.string(), "empty file");
        header_ = parse_y4m_header(line, path_.string());
    } catch (...) {
        std::fclose(file_);
        throw;
    }
    first_frame_offset_ = ftello(file_);
    scratch_.resize(header_.frame_bytes() - header_.luma_bytes());
}

Y4mReader::~Y4mReader() {
    if (file_) std::fclose(file_);
}

bool Y4mReader::read(cv::Mat& luma) {
    const std::string name = path_.string();
    if (!cut_.empty()) return false;
    std::string line, cut;
    if (!read_line(file_, line, name, "FRAME", &cut)) {
        if (!cut.empty()) cut_ = "frame " + std::to_string(frames_read_) + " is cut (" + cut + ")";
        return false;
    }
    if (line.compare(0, 5, "FRAME") != 0 || (line.size() > 5 && line[5] != ' '))
        throw ImageError(name, "bad Y4M frame marker after frame " + std::to_string(frames_read_) +
                                   " (expected FRAME, got '" + line.substr(0, 16) + "')");
    if (luma.rows != header_.height || luma.cols != header_.width || luma.type() != CV_8UC1 ||
        !luma.isContinuous())
        luma.create(header_.height, header_.width, CV_8UC1);
    const std::size_t pixels = static_cast<std::size_t>(header_.width) * header_.height;
    std::size_t got = 0;
    if (header_.bit_depth == 8) {
        got = std::fread(luma.data, 1, pixels, file_);
    } else {
        std::vector<std::uint8_t> wide(pixels * 2);
        got = std::fread(wide.data(), 1, wide.size(), file_);
        const int shift = header_.bit_depth - 8;
        for (std::size_t i = 0; got == wide.size() && i < pixels; ++i) {  // little-endian samples
            const unsigned v = unsigned{wide[2 * i]} | (unsigned{wide[2 * i + 1]} << 8);
            luma.data[i] = static_cast<std::uint8_t>(std::min(255u, v >> shift));
        }
    }
    if (got == header_.luma_bytes() && !scratch_.empty()) got += std::fread(scratch_.data(), 1, scratch_.size(), file_);
    if (got != header_.frame_bytes()) {
        cut_ = "frame " + std::to_string(frames_read_) + " is cut (" + std::to_string(got) + " of " +
               std::to_string(header_.frame_bytes()) + " bytes)";
        return false;
    }
    ++frames_read_;
    return true;
}

void Y4mReader::rewind() {
    if (fseeko(file_, static_cast<off_t>(first_frame_offset_), SEEK_SET) != 0)
        throw ImageError(path_.string(), std::string("cannot seek: ") + std::strerror(errno));
    frames_read_ = 0;
    cut_.clear();
}

// ---- Writer --------------------------------------------------------------------------------------

Y4mWriter::Y4mWriter(const std::filesystem::path& file, int width, int height, int fps_num, int fps_den,
                     Chroma chroma)
    : path_(file), width_(width), height_(height) {
    if (width <= 0 || height <= 0 || fps_num <= 0 || fps_den <= 0)
        throw std::invalid_argument("Y4mWriter: size and frame rate must be positive for " + file.string());
    file_ = std::fopen(file.c_str(), "wb");
    if (!file_) throw ImageError(file.string(), std::string("cannot create: ") + std::strerror(errno));
    const std::string header = "YUV4MPEG2 W" + std::to_string(width) + " H" + std::to_string(height) + " F" +
                               std::to_string(fps_num) + ":" + std::to_string(fps_den) + " Ip A1:1 C" +
                               (chroma == Chroma::mono ? "mono" : "420jpeg") + "\n";
    if (std::fwrite(header.data(), 1, header.size(), file_) != header.size()) {
        std::fclose(file_);
        file_ = nullptr;
        throw ImageError(file.string(), "write failed");
    }
    if (chroma == Chroma::yuv420) {
        const std::size_t cw = static_cast<std::size_t>((width + 1) / 2),
                          ch = static_cast<std::size_t>((height + 1) / 2);
        neutral_chroma_.assign(2 * cw * ch, 128);
    }
}

Y4mWriter::~Y4mWriter() {
    try {
        close();
    } catch (...) {
        // Destructors must not throw; call close() to learn of write errors.
    }
}

void Y4mWriter::write(const cv::Mat& luma) {
    if (!file_) throw ImageError(path_.string(), "write after close");
    if (luma.type() != CV_8UC1 || luma.cols != width_ || luma.rows != height_)
        throw std::invalid_argument("Y4mWriter: frame must be CV_8UC1 " + std::to_string(width_) + "x" +
                                    std::to_string(height_) + " for " + path_.string());
    bool ok = std::fwrite("FRAME\n", 1, 6, file_) == 6;
    for (int y = 0; ok && y < height_; ++y)
        ok = std::fwrite(luma.ptr(y), 1, static_cast<std::size_t>(width_), file_) ==
             static_cast<std::size_t>(width_);
    if (ok && !neutral_chroma_.empty())
        ok = std::fwrite(neutral_chroma_.data(), 1, neutral_chroma_.size(), file_) == neutral_chroma_.size();
    if (!ok) throw ImageError(path_.string(), "write failed (disk full?)");
    ++frames_written_;
}

void Y4mWriter::close() {
    if (!file_) return;
    const bool ok = std::fflush(file_) == 0;
    const bool closed = std::fclose(file_) == 0;
    file_ = nullptr;
    if (!ok || !closed) throw ImageError(path_.string(), "write failed on close (disk full?)");
}

}  // namespace facecap::hal
