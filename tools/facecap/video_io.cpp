// Video files for the host tools through FFmpeg.
#include "video_io.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <cstring>

#include "facecap/hal/image_io.hpp"

#if FACECAP_HAVE_FFMPEG
extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/imgutils.h>
#include <libavutil/log.h>
#include <libavutil/opt.h>
#include <libswscale/swscale.h>
}
#endif

namespace facecap::tools {
namespace fs = std::filesystem;

bool is_video_file(const fs::path& file) {
    std::string e = file.extension().string();
    for (char& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    static const std::array<const char*, 6> exts = {".mp4", ".mov", ".m4v", ".mkv", ".avi", ".webm"};
    return std::any_of(exts.begin(), exts.end(), [&](const char* x) { return e == x; });
}

namespace {
const char* const kNoFfmpeg =
    "video files need FFmpeg, and this facecap is built without it (a host build with libavformat-dev, "
    "libavcodec-dev and libswscale-dev has it); or give the frames as JPEG/PNG files";
}

std::string video_unsupported_message(const fs::path& file) {
    return file.string() + ": " + kNoFfmpeg;
}

#if FACECAP_HAVE_FFMPEG

bool video_supported() {
    return true;
}

namespace {

std::string av_error(int rc) {
    char buf[AV_ERROR_MAX_STRING_SIZE] = {};
    av_strerror(rc, buf, sizeof buf);
    return buf;
}

struct InputDel {
    void operator()(AVFormatContext* p) const { avformat_close_input(&p); }
};
struct OutputDel {
    void operator()(AVFormatContext* p) const {
        if (!(p->oformat->flags & AVFMT_NOFILE)) avio_closep(&p->pb);
        avformat_free_context(p);
    }
};
struct CodecDel {
    void operator()(AVCodecContext* p) const { avcodec_free_context(&p); }
};
struct PacketDel {
    void operator()(AVPacket* p) const { av_packet_free(&p); }
};
struct FrameDel {
    void operator()(AVFrame* p) const { av_frame_free(&p); }
};
struct SwsDel {
    void operator()(SwsContext* p) const { sws_freeContext(p); }
};
using CodecPtr = std::unique_ptr<AVCodecContext, CodecDel>;
using PacketPtr = std::unique_ptr<AVPacket, PacketDel>;
using FramePtr = std::unique_ptr<AVFrame, FrameDel>;

// A cached converter into `sws` (kept across frames of one size and format).
SwsContext* converter(std::unique_ptr<SwsContext, SwsDel>& sws, int w, int h, AVPixelFormat from,
                      AVPixelFormat to, int flags) {
    SwsContext* c = sws_getCachedContext(sws.get(), w, h, from, w, h, to, flags, nullptr, nullptr, nullptr);
    if (c != sws.get()) {
        (void)sws.release();  // sws_getCachedContext freed the old one
        sws.reset(c);
    }
    return c;
}

// FFmpeg's own log is quiet: errors reach the user as exceptions naming the file.
void quiet_ffmpeg() {
    static const bool once = [] {
        av_log_set_level(AV_LOG_ERROR);
        return true;
    }();
    (void)once;
}

// An opened container and its best video stream.
struct Input {
    std::unique_ptr<AVFormatContext, InputDel> fmt;
    int stream = -1;
    const AVCodec* codec = nullptr;

    explicit Input(const fs::path& file) {
        quiet_ffmpeg();
        const std::string name = file.string();
        AVFormatContext* f = nullptr;
        int rc = avformat_open_input(&f, name.c_str(), nullptr, nullptr);
        if (rc < 0) throw hal::ImageError(name, "cannot open as a video (" + av_error(rc) + ")");
        fmt.reset(f);
        rc = avformat_find_stream_info(f, nullptr);
        if (rc < 0) throw hal::ImageError(name, "cannot read the stream information (" + av_error(rc) + ")");
        stream = av_find_best_stream(f, AVMEDIA_TYPE_VIDEO, -1, -1, &codec, 0);
        if (stream < 0)
            throw hal::ImageError(name, stream == AVERROR_DECODER_NOT_FOUND
                                            ? "no decoder for its video stream"
                                            : "no video stream");
    }
    AVStream* video() const { return fmt->streams[stream]; }
};

}  // namespace

struct VideoReader::Impl {
    std::string name;
    Input in;
    CodecPtr dec_ptr{avcodec_alloc_context3(in.codec)};
    PacketPtr pkt_ptr{av_packet_alloc()};
    FramePtr frame_ptr{av_frame_alloc()};
    std::unique_ptr<SwsContext, SwsDel> sws;
    AVCodecContext* dec = dec_ptr.get();
    AVPacket* pkt = pkt_ptr.get();
    AVFrame* frame = frame_ptr.get();
    bool draining = false;
    std::int64_t read = 0;

    explicit Impl(const fs::path& file) : name(file.string()), in(file) {
        if (!dec || !pkt || !frame) throw hal::ImageError(name, "out of memory");
        int rc = avcodec_parameters_to_context(dec, in.video()->codecpar);
        if (rc >= 0) rc = avcodec_open2(dec, in.codec, nullptr);
        if (rc < 0)
            throw hal::ImageError(
                name, std::string("cannot open the ") + in.codec->name + " decoder (" + av_error(rc) + ")");
    }

    // Sends the next packet of the stream (or the flush at its end) to the decoder.
    void feed() {
        while (true) {
            const int rc = av_read_frame(in.fmt.get(), pkt);
            if (rc < 0) {
                draining = true;
                avcodec_send_packet(dec, nullptr);
                return;
            }
            if (pkt->stream_index != in.stream) {
                av_packet_unref(pkt);
                continue;
            }
            const int sent = avcodec_send_packet(dec, pkt);
            av_packet_unref(pkt);
            if (sent < 0 && sent != AVERROR(EAGAIN)) {
                ++read;
                throw hal::ImageError(name, "frame " + std::to_string(read - 1) + ": " + av_error(sent));
            }
            return;
        }
    }

    void to_luma(cv::Mat& out) {
        const int w = frame->width, h = frame->height;
        out.create(h, w, CV_8UC1);
        const auto f = static_cast<AVPixelFormat>(frame->format);
        if (f == AV_PIX_FMT_GRAY8 ||
            ((f == AV_PIX_FMT_YUVJ420P || f == AV_PIX_FMT_YUVJ422P || f == AV_PIX_FMT_YUVJ444P))) {
            for (int y = 0; y < h; ++y)
                std::memcpy(out.ptr(y), frame->data[0] + static_cast<std::ptrdiff_t>(y) * frame->linesize[0],
                            static_cast<std::size_t>(w));
            return;
        }
        SwsContext* c =
            converter(sws, w, h, f, AV_PIX_FMT_GRAY8, SWS_POINT | SWS_BITEXACT | SWS_ACCURATE_RND);
        if (!c)
            throw hal::ImageError(name, std::string("cannot convert pixel format ") + av_get_pix_fmt_name(f));
        int* inv = nullptr;
        int* tab = nullptr;
        int src_range = 0, dst_range = 0, brightness = 0, contrast = 0, saturation = 0;
        if (sws_getColorspaceDetails(c, &inv, &src_range, &tab, &dst_range, &brightness, &contrast,
                                     &saturation) >= 0) {
            if (frame->color_range == AVCOL_RANGE_JPEG) src_range = 1;
            sws_setColorspaceDetails(c, inv, src_range, tab, 1, brightness, contrast, saturation);
        }
        std::uint8_t* dst[4] = {out.ptr(), nullptr, nullptr, nullptr};
        int dst_stride[4] = {static_cast<int>(out.step[0]), 0, 0, 0};
        sws_scale(c, frame->data, frame->linesize, 0, h, dst, dst_stride);
    }
};

VideoReader::VideoReader(const fs::path& file) : impl_(std::make_unique<Impl>(file)) {}
VideoReader::~VideoReader() = default;

bool VideoReader::read(cv::Mat& luma) {
    while (true) {
        const int rc = avcodec_receive_frame(impl_->dec, impl_->frame);
        if (rc == 0) {
            impl_->to_luma(luma);
            av_frame_unref(impl_->frame);
            ++impl_->read;
            return true;
        }
        if (rc == AVERROR_EOF) return false;
        if (rc != AVERROR(EAGAIN)) {
            ++impl_->read;  // the frame is lost; the next call goes on with the one after it
            throw hal::ImageError(impl_->name,
                                  "frame " + std::to_string(impl_->read - 1) + ": " + av_error(rc));
        }
        if (impl_->draining) return false;
        impl_->feed();
    }
}

std::int64_t VideoReader::frames_read() const {
    return impl_->read;
}
cv::Size VideoReader::size() const {
    return {impl_->dec->width, impl_->dec->height};
}

int VideoReader::fps_num() const {
    const AVRational r = impl_->in.video()->avg_frame_rate;
    return r.num > 0 && r.den > 0 ? r.num : 25;
}
int VideoReader::fps_den() const {
    const AVRational r = impl_->in.video()->avg_frame_rate;
    return r.num > 0 && r.den > 0 ? r.den : 1;
}

std::int64_t VideoReader::count_frames(const fs::path& file) {
    Input in(file);
    PacketPtr pkt(av_packet_alloc());
    if (!pkt) throw hal::ImageError(file.string(), "out of memory");
    std::int64_t n = 0;
    while (av_read_frame(in.fmt.get(), pkt.get()) >= 0) {
        if (pkt->stream_index == in.stream) ++n;
        av_packet_unref(pkt.get());
    }
    return n;
}

struct VideoWriter::Impl {
    std::string name;
    std::unique_ptr<AVFormatContext, OutputDel> oc_ptr;
    CodecPtr enc_ptr;
    FramePtr frame_ptr{av_frame_alloc()};
    PacketPtr pkt_ptr{av_packet_alloc()};
    std::unique_ptr<SwsContext, SwsDel> sws;
    AVFormatContext* oc = nullptr;
    AVCodecContext* enc = nullptr;
    AVStream* st = nullptr;
    AVFrame* frame = frame_ptr.get();
    AVPacket* pkt = pkt_ptr.get();
    cv::Size size, coded;
    std::int64_t written = 0;
    bool header = false, closed = false;

    Impl(const fs::path& file, cv::Size sz, int fps_num, int fps_den, const std::string& codec_name)
        : name(file.string()), size(sz) {
        quiet_ffmpeg();
        if (!frame || !pkt) throw hal::ImageError(name, "out of memory");
        if (sz.width <= 0 || sz.height <= 0) throw hal::ImageError(name, "empty frame size");
        int rc = avformat_alloc_output_context2(&oc, nullptr, nullptr, name.c_str());
        if (rc < 0 || !oc)
            throw hal::ImageError(name, "no video container for this extension (" + av_error(rc) + ")");
        oc_ptr.reset(oc);
        const AVCodec* codec = nullptr;
        if (!codec_name.empty()) {
            codec = avcodec_find_encoder_by_name(codec_name.c_str());
            if (!codec || codec->type != AVMEDIA_TYPE_VIDEO)
                throw hal::ImageError(name, "no video encoder '" + codec_name + "' in this FFmpeg");
        } else {
            codec = avcodec_find_encoder_by_name("libx264");
            if (!codec) codec = avcodec_find_encoder(AV_CODEC_ID_MPEG4);
            if (!codec)
                throw hal::ImageError(name, "this FFmpeg has neither the libx264 nor the mpeg4 encoder");
        }
        if (avformat_query_codec(oc->oformat, codec->id, FF_COMPLIANCE_NORMAL) != 1)
            throw hal::ImageError(
                name, std::string("the ") + oc->oformat->name + " container cannot hold " + codec->name);
        enc_ptr.reset(avcodec_alloc_context3(codec));
        enc = enc_ptr.get();
        if (!enc) throw hal::ImageError(name, "out of memory");
        enc->pix_fmt = pick_format(codec);
        const bool sub = enc->pix_fmt == AV_PIX_FMT_YUV420P || enc->pix_fmt == AV_PIX_FMT_YUV422P;
        coded = sub ? cv::Size((sz.width + 1) & ~1, (sz.height + 1) & ~1) : sz;
        enc->width = coded.width;
        enc->height = coded.height;
        enc->time_base = AVRational{fps_den, fps_num};
        enc->framerate = AVRational{fps_num, fps_den};
        enc->gop_size = 25;
        if (codec->id == AV_CODEC_ID_MPEG4) {
            enc->flags |= AV_CODEC_FLAG_QSCALE;
            enc->global_quality = FF_QP2LAMBDA * 3;
        }
        if (std::strcmp(codec->name, "libx264") == 0) {
            av_opt_set(enc->priv_data, "preset", "veryfast", 0);
            av_opt_set(enc->priv_data, "crf", "20", 0);
        }
        if (oc->oformat->flags & AVFMT_GLOBALHEADER) enc->flags |= AV_CODEC_FLAG_GLOBAL_HEADER;
        rc = avcodec_open2(enc, codec, nullptr);
        if (rc < 0)
            throw hal::ImageError(
                name, std::string("cannot open the ") + codec->name + " encoder (" + av_error(rc) + ")");
        st = avformat_new_stream(oc, nullptr);
        if (!st) throw hal::ImageError(name, "out of memory");
        st->time_base = enc->time_base;
        avcodec_parameters_from_context(st->codecpar, enc);
        if (!(oc->oformat->flags & AVFMT_NOFILE)) {
            rc = avio_open(&oc->pb, name.c_str(), AVIO_FLAG_WRITE);
            if (rc < 0) throw hal::ImageError(name, "cannot create (" + av_error(rc) + ")");
        }
        rc = avformat_write_header(oc, nullptr);
        if (rc < 0) throw hal::ImageError(name, "cannot write the header (" + av_error(rc) + ")");
        header = true;
        frame->format = enc->pix_fmt;
        frame->width = coded.width;
        frame->height = coded.height;
        rc = av_frame_get_buffer(frame, 0);
        if (rc < 0) throw hal::ImageError(name, "out of memory");
    }
    // yuv420p where the encoder has it (plays everywhere), else the encoder's first format.
    static AVPixelFormat pick_format(const AVCodec* codec) {
        if (!codec->pix_fmts) return AV_PIX_FMT_YUV420P;
        for (const AVPixelFormat* p = codec->pix_fmts; *p != AV_PIX_FMT_NONE; ++p)
            if (*p == AV_PIX_FMT_YUV420P) return *p;
        return codec->pix_fmts[0];
    }

    void drain(AVFrame* f) {
        int rc = avcodec_send_frame(enc, f);
        if (rc < 0 && rc != AVERROR_EOF)
            throw hal::ImageError(name, "encoding failed (" + av_error(rc) + ")");
        while ((rc = avcodec_receive_packet(enc, pkt)) == 0) {
            if (pkt->duration <= 0)
                pkt->duration = 1;  // one frame: else MP4 drops the last frame from its edit list
            av_packet_rescale_ts(pkt, enc->time_base, st->time_base);
            pkt->stream_index = st->index;
            rc = av_interleaved_write_frame(oc, pkt);
            if (rc < 0) throw hal::ImageError(name, "write failed (" + av_error(rc) + ")");
        }
        if (rc != AVERROR(EAGAIN) && rc != AVERROR_EOF)
            throw hal::ImageError(name, "encoding failed (" + av_error(rc) + ")");
    }
};

VideoWriter::VideoWriter(const fs::path& file, cv::Size size, int fps_num, int fps_den,
                         const std::string& codec)
    : impl_(std::make_unique<Impl>(file, size, fps_num, fps_den, codec)) {}

VideoWriter::~VideoWriter() {
    try {
        close();
    } catch (const std::exception&) {
    }
}

void VideoWriter::write(const cv::Mat& in) {
    Impl& m = *impl_;
    if (m.closed) throw hal::ImageError(m.name, "write after close");
    if (in.size() != m.size || (in.type() != CV_8UC3 && in.type() != CV_8UC1))
        throw hal::ImageError(m.name, "frame of another size or type than the video's");
    cv::Mat src = in;
    if (m.coded != m.size) {
        src = cv::Mat::zeros(m.coded, in.type());
        in.copyTo(src(cv::Rect(0, 0, in.cols, in.rows)));
    }
    const AVPixelFormat from = in.type() == CV_8UC3 ? AV_PIX_FMT_BGR24 : AV_PIX_FMT_GRAY8;
    SwsContext* c = converter(m.sws, m.coded.width, m.coded.height, from, m.enc->pix_fmt,
                              SWS_BICUBIC | SWS_BITEXACT | SWS_ACCURATE_RND);
    if (!c) throw hal::ImageError(m.name, "cannot convert to the encoder's pixel format");
    const int rc = av_frame_make_writable(m.frame);
    if (rc < 0) throw hal::ImageError(m.name, "out of memory");
    const std::uint8_t* data[4] = {src.ptr(), nullptr, nullptr, nullptr};
    const int stride[4] = {static_cast<int>(src.step[0]), 0, 0, 0};
    sws_scale(c, data, stride, 0, m.coded.height, m.frame->data, m.frame->linesize);
    m.frame->pts = m.written++;
    m.drain(m.frame);
}

void VideoWriter::close() {
    Impl& m = *impl_;
    if (m.closed) return;
    m.closed = true;
    m.drain(nullptr);
    int rc = av_write_trailer(m.oc);
    if (rc < 0) throw hal::ImageError(m.name, "cannot write the trailer (" + av_error(rc) + ")");
    if (!(m.oc->oformat->flags & AVFMT_NOFILE)) {
        rc = avio_closep(&m.oc->pb);
        if (rc < 0) throw hal::ImageError(m.name, "write failed (" + av_error(rc) + ")");
    }
}

std::int64_t VideoWriter::frames_written() const {
    return impl_->written;
}
std::string VideoWriter::codec() const {
    return impl_->enc->codec->name;
}

#else  // no FFmpeg: the types exist, their use is refused with the message

bool video_supported() {
    return false;
}

struct VideoReader::Impl {};
VideoReader::VideoReader(const fs::path& file) {
    throw hal::ImageError(file.string(), kNoFfmpeg);
}
VideoReader::~VideoReader() = default;
bool VideoReader::read(cv::Mat&) {
    return false;
}
std::int64_t VideoReader::frames_read() const {
    return 0;
}
cv::Size VideoReader::size() const {
    return {};
}
int VideoReader::fps_num() const {
    return 25;
}
int VideoReader::fps_den() const {
    return 1;
}
std::int64_t VideoReader::count_frames(const fs::path& file) {
    throw hal::ImageError(file.string(), kNoFfmpeg);
}

struct VideoWriter::Impl {};
VideoWriter::VideoWriter(const fs::path& file, cv::Size, int, int, const std::string&) {
    throw hal::ImageError(file.string(), kNoFfmpeg);
}
VideoWriter::~VideoWriter() = default;
void VideoWriter::write(const cv::Mat&) {}
void VideoWriter::close() {}
std::int64_t VideoWriter::frames_written() const {
    return 0;
}
std::string VideoWriter::codec() const {
    return {};
}

#endif

}  // namespace facecap::tools
