// JPEG (libjpeg-turbo) and binary PGM/PPM reading and writing as luma cv::Mat.
#include "facecap/hal/image_io.hpp"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <system_error>

#include <turbojpeg.h>

#include "facecap/hal/internal/file_util.hpp"

namespace facecap::hal {

// ---- JPEG ----------------------------------------------------------------------------------------

JpegDecoder::JpegDecoder() : handle_(tjInitDecompress()) {
    if (!handle_)
        throw std::runtime_error(std::string("libjpeg-turbo: cannot create a decoder: ") + tjGetErrorStr());
}

JpegDecoder::~JpegDecoder() {
    tjDestroy(static_cast<tjhandle>(handle_));
}

cv::Size JpegDecoder::peek_size(const std::uint8_t* data, std::size_t size, const std::string& name) {
    if (size < 4 || data[0] != 0xFF || data[1] != 0xD8)
        throw ImageError(name, "not a JPEG (no SOI marker FF D8)");
    int width = 0, height = 0, subsamp = 0, colorspace = 0;
    auto h = static_cast<tjhandle>(handle_);
    if (tjDecompressHeader3(h, data, static_cast<unsigned long>(size), &width, &height, &subsamp,
                            &colorspace) != 0)
        throw ImageError(name, std::string("corrupt JPEG header: ") + tjGetErrorStr2(h));
    if (width <= 0 || height <= 0)
        throw ImageError(name, "corrupt JPEG header: no frame size (truncated before the SOF marker?)");
    if (static_cast<std::size_t>(width) * static_cast<std::size_t>(height) > kMaxImagePixels)
        throw ImageError(
            name, "JPEG size " + std::to_string(width) + "x" + std::to_string(height) + " out of range");
    return {width, height};
}

void JpegDecoder::decode_luma(const std::uint8_t* data, std::size_t size, const std::string& name,
                              cv::Mat& out) {
    const cv::Size s = peek_size(data, size, name);
    if (out.rows != s.height || out.cols != s.width || out.type() != CV_8UC1 || !out.isContinuous())
        out.create(s, CV_8UC1);
    auto h = static_cast<tjhandle>(handle_);
    // STOPONWARNING: a truncated or damaged entropy stream is a libjpeg *warning*; refuse such frames.
    const int flags = TJFLAG_STOPONWARNING;
    if (tjDecompress2(h, data, static_cast<unsigned long>(size), out.data, s.width,
                      static_cast<int>(out.step[0]), s.height, TJPF_GRAY, flags) != 0) {
        const bool warning = tjGetErrorCode(h) == TJERR_WARNING;
        throw ImageError(name, std::string(warning ? "corrupt or truncated JPEG data: " : "corrupt JPEG: ") +
                                   tjGetErrorStr2(h));
    }
}

cv::Mat decode_jpeg_luma(const std::uint8_t* data, std::size_t size, const std::string& name) {
    JpegDecoder decoder;
    cv::Mat out;
    decoder.decode_luma(data, size, name, out);
    return out;
}

std::vector<std::uint8_t> encode_jpeg(const cv::Mat& image, int quality) {
    if (quality < 1 || quality > 100)
        throw std::invalid_argument("JPEG quality " + std::to_string(quality) + " is not in 1..100");
    if (image.empty()) throw std::invalid_argument("encode_jpeg: empty image");
    int pixel_format = 0, subsamp = 0;
    if (image.type() == CV_8UC1) {
        pixel_format = TJPF_GRAY;
        subsamp = TJSAMP_GRAY;
    } else if (image.type() == CV_8UC3) {
        pixel_format = TJPF_BGR;
        subsamp = TJSAMP_420;
    } else {
        throw std::invalid_argument("encode_jpeg: need CV_8UC1 or CV_8UC3, got type " +
                                    std::to_string(image.type()));
    }
    tjhandle h = tjInitCompress();
    if (!h)
        throw std::runtime_error(std::string("libjpeg-turbo: cannot create an encoder: ") + tjGetErrorStr());
    unsigned char* jpeg = nullptr;
    unsigned long jpeg_size = 0;
    const int rc = tjCompress2(h, image.data, image.cols, static_cast<int>(image.step[0]), image.rows,
                               pixel_format, &jpeg, &jpeg_size, subsamp, quality, 0);
    std::string err = rc != 0 ? tjGetErrorStr2(h) : "";
    tjDestroy(h);
    if (rc != 0) {
        tjFree(jpeg);
        throw std::runtime_error("JPEG encoding failed: " + err);
    }
    std::vector<std::uint8_t> bytes(jpeg, jpeg + jpeg_size);
    tjFree(jpeg);
    return bytes;
}

void write_jpeg(const std::filesystem::path& file, const cv::Mat& image, int quality) {
    const auto bytes = encode_jpeg(image, quality);
    internal::write_file(file, bytes.data(), bytes.size());
}

// ---- PGM / PPM -----------------------------------------------------------------------------------
namespace {

// Reads the header fields of a binary PNM: magic, width, height, maxval, with '#' comments allowed.
struct PnmHeader {
    char kind = 0;  // '5' (PGM) or '6' (PPM)
    int width = 0;
    int height = 0;
    int maxval = 0;
    std::size_t data_offset = 0;
};

PnmHeader parse_pnm_header(const std::uint8_t* data, std::size_t size, const std::string& name) {
    PnmHeader h;
    h.kind = static_cast<char>(data[1]);
    std::size_t pos = 2;
    auto skip_space_and_comments = [&] {
        while (pos < size) {
            if (data[pos] == '#') {
                while (pos < size && data[pos] != '\n') ++pos;
            } else if (std::isspace(data[pos])) {
                ++pos;
            } else {
                break;
            }
        }
    };
    auto read_int = [&](const char* what) {
        skip_space_and_comments();
        if (pos >= size) throw ImageError(name, std::string("truncated PNM header: no ") + what);
        if (!std::isdigit(data[pos]))
            throw ImageError(name, std::string("bad PNM header: ") + what + " is not a number");
        long v = 0;
        while (pos < size && std::isdigit(data[pos])) {
            v = v * 10 + (data[pos] - '0');
            if (v > 1'000'000'000L)
                throw ImageError(name, std::string("bad PNM header: ") + what + " too large");
            ++pos;
        }
        return static_cast<int>(v);
    };
    h.width = read_int("width");
    h.height = read_int("height");
    h.maxval = read_int("maxval");
    if (pos >= size || !std::isspace(data[pos])) throw ImageError(name, "truncated PNM header after maxval");
    h.data_offset = pos + 1;  // exactly one whitespace byte before the samples
    if (h.width <= 0 || h.height <= 0 ||
        static_cast<std::size_t>(h.width) * static_cast<std::size_t>(h.height) > kMaxImagePixels)
        throw ImageError(
            name, "PNM size " + std::to_string(h.width) + "x" + std::to_string(h.height) + " out of range");
    if (h.maxval < 1 || h.maxval > 65535)
        throw ImageError(name, "PNM maxval " + std::to_string(h.maxval) + " is not in 1..65535");
    return h;
}

// Sample scaled to 0..255 by rounding v * 255 / maxval.
inline std::uint8_t scale_sample(unsigned v, unsigned maxval) {
    if (v > maxval) v = maxval;
    return static_cast<std::uint8_t>((v * 255u + maxval / 2) / maxval);
}

cv::Mat decode_pnm(const std::uint8_t* data, std::size_t size, const std::string& name) {
    const PnmHeader h = parse_pnm_header(data, size, name);
    const std::size_t channels = h.kind == '6' ? 3 : 1;
    const std::size_t bytes_per_sample = h.maxval > 255 ? 2 : 1;
    const std::size_t pixels = static_cast<std::size_t>(h.width) * static_cast<std::size_t>(h.height);
    const std::size_t need = pixels * channels * bytes_per_sample;
    if (size - h.data_offset < need)
        throw ImageError(name, std::string("truncated ") + (channels == 3 ? "PPM" : "PGM") + ": " +
                                   std::to_string(size - h.data_offset) + " bytes of samples, need " +
                                   std::to_string(need) + " for " + std::to_string(h.width) + "x" +
                                   std::to_string(h.height));
    cv::Mat out(h.height, h.width, CV_8UC1);
    const std::uint8_t* src = data + h.data_offset;
    const unsigned maxval = static_cast<unsigned>(h.maxval);
    auto sample = [&](std::size_t i) -> std::uint8_t {
        if (bytes_per_sample == 2) return scale_sample((unsigned{src[2 * i]} << 8) | src[2 * i + 1], maxval);
        return maxval == 255 ? src[i] : scale_sample(src[i], maxval);
    };
    std::uint8_t* dst = out.data;
    if (channels == 1) {
        for (std::size_t i = 0; i < pixels; ++i) dst[i] = sample(i);
    } else {
        for (std::size_t i = 0; i < pixels; ++i) {
            const unsigned r = sample(3 * i), g = sample(3 * i + 1), b = sample(3 * i + 2);
            dst[i] = static_cast<std::uint8_t>((77u * r + 150u * g + 29u * b + 128u) >> 8);
        }
    }
    return out;
}

void write_pnm(const std::filesystem::path& file, const cv::Mat& image, char kind) {
    const int channels = kind == '6' ? 3 : 1;
    const bool wide = image.depth() == CV_16U;
    const std::string header = std::string("P") + kind + "\n" + std::to_string(image.cols) + " " +
                               std::to_string(image.rows) + "\n" + (wide ? "65535" : "255") + "\n";
    std::vector<std::uint8_t> bytes(header.begin(), header.end());
    const std::size_t row_bytes = static_cast<std::size_t>(image.cols) * channels * (wide ? 2 : 1);
    bytes.reserve(bytes.size() + row_bytes * image.rows);
    for (int y = 0; y < image.rows; ++y) {
        if (wide) {
            const auto* row = image.ptr<std::uint16_t>(y);
            for (int x = 0; x < image.cols; ++x) {
                bytes.push_back(static_cast<std::uint8_t>(row[x] >> 8));
                bytes.push_back(static_cast<std::uint8_t>(row[x] & 0xFF));
            }
        } else if (channels == 3) {
            const auto* row = image.ptr<cv::Vec3b>(y);
            for (int x = 0; x < image.cols; ++x) {  // BGR in memory, RGB in the file
                bytes.push_back(row[x][2]);
                bytes.push_back(row[x][1]);
                bytes.push_back(row[x][0]);
            }
        } else {
            const auto* row = image.ptr<std::uint8_t>(y);
            bytes.insert(bytes.end(), row, row + image.cols);
        }
    }
    internal::write_file(file, bytes.data(), bytes.size());
}

}  // namespace

void write_pgm(const std::filesystem::path& file, const cv::Mat& grey) {
    if (grey.empty() || (grey.type() != CV_8UC1 && grey.type() != CV_16UC1))
        throw std::invalid_argument("write_pgm: need a non-empty CV_8UC1 or CV_16UC1 image for " +
                                    file.string());
    write_pnm(file, grey, '5');
}

void write_ppm(const std::filesystem::path& file, const cv::Mat& bgr) {
    if (bgr.empty() || bgr.type() != CV_8UC3)
        throw std::invalid_argument("write_ppm: need a non-empty CV_8UC3 image for " + file.string());
    write_pnm(file, bgr, '6');
}

// ---- By magic bytes -------------------------------------------------------------------------------

cv::Mat decode_luma(const std::uint8_t* data, std::size_t size, const std::string& name) {
    if (size == 0) throw ImageError(name, "empty file");
    if (size >= 2 && data[0] == 0xFF && data[1] == 0xD8) return decode_jpeg_luma(data, size, name);
    if (size >= 2 && data[0] == 'P') {
        switch (data[1]) {
            case '5':
            case '6':
                return decode_pnm(data, size, name);
            case '1':
            case '2':
            case '3':
                throw ImageError(name, "unsupported format: ASCII PNM (P" + std::string(1, char(data[1])) +
                                           "); only binary P5/P6 are read");
            case '4':
                throw ImageError(name, "unsupported format: PBM bitmap (P4)");
            case '7':
                throw ImageError(name, "unsupported format: PAM (P7)");
            default:
                break;
        }
    }
    static const std::uint8_t png[] = {0x89, 'P', 'N', 'G'};
    if (size >= 4 && std::memcmp(data, png, 4) == 0) throw ImageError(name, "unsupported format: PNG");
    if (size >= 9 && std::memcmp(data, "YUV4MPEG2", 9) == 0)
        throw ImageError(name, "unsupported format for a single image: Y4M (read it with Y4mReader)");
    if (size >= 2 && data[0] == 'B' && data[1] == 'M') throw ImageError(name, "unsupported format: BMP");
    throw ImageError(name, "unsupported format: not JPEG, PGM (P5) or PPM (P6)");
}

std::vector<std::filesystem::path> list_image_files(const std::filesystem::path& dir) {
    std::error_code ec;
    if (!std::filesystem::is_directory(dir, ec))
        throw ImageError(dir.string(),
                         std::filesystem::exists(dir, ec) ? "not a directory" : "directory not found");
    std::vector<std::filesystem::path> files;
    for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
        if (!entry.is_regular_file(ec)) continue;
        std::string ext = entry.path().extension().string();
        for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
        if (ext == ".jpg" || ext == ".jpeg" || ext == ".pgm" || ext == ".ppm") files.push_back(entry.path());
    }
    if (ec) throw ImageError(dir.string(), "cannot list: " + ec.message());
    std::sort(files.begin(), files.end());
    return files;
}

cv::Mat read_luma(const std::filesystem::path& file) {
    const std::vector<std::uint8_t> bytes = internal::read_file(file);
    return decode_luma(bytes.data(), bytes.size(), file.string());
}

}  // namespace facecap::hal
