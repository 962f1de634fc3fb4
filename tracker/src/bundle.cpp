// Model bundle serialisation: little-endian fields written one by one, CRC-32 (zlib) over the payload.
#include "facecap/tracker/bundle.hpp"

#include <cstring>
#include <fstream>
#include <sstream>

#include <zlib.h>

#include "facecap/tracker/error.hpp"

namespace facecap::tracker {
namespace {

constexpr std::size_t kHeaderBytes = 4 + 4 + 8 + 4;  // magic, version, payload size, CRC-32
constexpr std::uint64_t kMaxCount = 1u << 28;

class Writer {
public:
    void u8(std::uint8_t v) { b_.push_back(v); }
    void u32(std::uint32_t v) {
        for (int i = 0; i < 4; ++i) b_.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
    }
    void u64(std::uint64_t v) {
        for (int i = 0; i < 8; ++i) b_.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
    }
    void i32(std::int32_t v) { u32(static_cast<std::uint32_t>(v)); }
    void f64(double v) {
        std::uint64_t u;
        std::memcpy(&u, &v, 8);
        u64(u);
    }
    void f32(float v) {
        std::uint32_t u;
        std::memcpy(&u, &v, 4);
        u32(u);
    }
    void str(const std::string& s) {
        u64(s.size());
        b_.insert(b_.end(), s.begin(), s.end());
    }
    void f64s(const std::vector<double>& v) {
        u64(v.size());
        for (double x : v) f64(x);
    }
    void f32s(const float* p, std::size_t n) {
        u64(n);
        for (std::size_t i = 0; i < n; ++i) f32(p[i]);
    }
    void i16s(const std::vector<std::int16_t>& v) {
        u64(v.size());
        for (std::int16_t x : v) {
            b_.push_back(static_cast<std::uint8_t>(static_cast<std::uint16_t>(x)));
            b_.push_back(static_cast<std::uint8_t>(static_cast<std::uint16_t>(x) >> 8));
        }
    }
    void i64s(const std::vector<std::int64_t>& v) {
        u64(v.size());
        for (std::int64_t x : v) u64(static_cast<std::uint64_t>(x));
    }
    std::vector<std::uint8_t>& bytes() { return b_; }

private:
    std::vector<std::uint8_t> b_;
};

class Reader {
public:
    Reader(const std::uint8_t* p, std::size_t n, std::string source) : p_(p), n_(n), source_(std::move(source)) {}
    [[noreturn]] void fail(const std::string& what) const {
        throw InputError(source_, 0, what + " (at payload byte " + std::to_string(pos_) + ")");
    }
    void need(std::uint64_t k, const std::string& what) {
        if (k > n_ - pos_) fail("truncated: " + what + " needs " + std::to_string(k) + " bytes, " + std::to_string(n_ - pos_) + " left");
    }
    std::uint8_t u8(const std::string& what) {
        need(1, what);
        return p_[pos_++];
    }
    std::uint32_t u32(const std::string& what) {
        need(4, what);
        std::uint32_t v = 0;
        for (int i = 0; i < 4; ++i) v |= static_cast<std::uint32_t>(p_[pos_ + i]) << (8 * i);
        pos_ += 4;
        return v;
    }
    std::uint64_t u64(const std::string& what) {
        need(8, what);
        std::uint64_t v = 0;
        for (int i = 0; i < 8; ++i) v |= static_cast<std::uint64_t>(p_[pos_ + i]) << (8 * i);
        pos_ += 8;
        return v;
    }
    std::int32_t i32(const std::string& what) { return static_cast<std::int32_t>(u32(what)); }
    double f64(const std::string& what) {
        const std::uint64_t u = u64(what);
        double v;
        std::memcpy(&v, &u, 8);
        return v;
    }
    float f32(const std::string& what) {
        const std::uint32_t u = u32(what);
        float v;
        std::memcpy(&v, &u, 4);
        return v;
    }
    std::uint64_t count(const std::string& what, std::uint64_t expected = UINT64_MAX, std::uint64_t elem = 1) {
        const std::uint64_t c = u64(what + " count");
        if (c > kMaxCount) fail(what + ": count " + std::to_string(c) + " is implausible");
        if (expected != UINT64_MAX && c != expected)
            fail(what + ": " + std::to_string(c) + " values, expected " + std::to_string(expected));
        need(c * elem, what);
        return c;
    }
    std::string str(const std::string& what) {
        const std::uint64_t c = count(what);
        std::string s(reinterpret_cast<const char*>(p_ + pos_), c);
        pos_ += c;
        return s;
    }
    std::vector<double> f64s(const std::string& what, std::uint64_t expected = UINT64_MAX) {
        const std::uint64_t c = count(what, expected, 8);
        std::vector<double> v(c);
        for (auto& x : v) x = f64(what);
        return v;
    }
    void f32s(float* out, std::uint64_t expected, const std::string& what) {
        count(what, expected, 4);
        for (std::uint64_t i = 0; i < expected; ++i) out[i] = f32(what);
    }
    std::vector<std::int16_t> i16s(const std::string& what, std::uint64_t expected) {
        count(what, expected, 2);
        std::vector<std::int16_t> v(expected);
        for (auto& x : v) {
            x = static_cast<std::int16_t>(static_cast<std::uint16_t>(p_[pos_] | (p_[pos_ + 1] << 8)));
            pos_ += 2;
        }
        return v;
    }
    std::vector<std::int64_t> i64s(const std::string& what, std::uint64_t expected) {
        count(what, expected, 8);
        std::vector<std::int64_t> v(expected);
        for (auto& x : v) x = static_cast<std::int64_t>(u64(what));
        return v;
    }
    bool done() const { return pos_ == n_; }

private:
    const std::uint8_t* p_;
    std::size_t n_;
    std::size_t pos_ = 0;
    std::string source_;
};

void write_rows(Writer& w, const QuantizedRows& r) {
    w.i32(r.rows);
    w.i32(r.cols);
    w.i16s(r.q);
    w.f64s(r.scale);
    w.i64s(r.sums);
}

QuantizedRows read_rows(Reader& r, const std::string& what, int rows, int cols) {
    QuantizedRows q;
    q.rows = r.i32(what + " rows");
    q.cols = r.i32(what + " columns");
    if (q.rows != rows || q.cols != cols)
        r.fail(what + ": " + std::to_string(q.rows) + "x" + std::to_string(q.cols) + ", expected " + std::to_string(rows) +
               "x" + std::to_string(cols));
    q.q = r.i16s(what, static_cast<std::uint64_t>(rows) * static_cast<std::uint64_t>(cols));
    q.scale = r.f64s(what + " scales", static_cast<std::uint64_t>(rows));
    q.sums = r.i64s(what + " sums", static_cast<std::uint64_t>(rows));
    return q;
}

void write_matrix(Writer& w, const Eigen::MatrixXf& m) {
    w.i32(static_cast<std::int32_t>(m.rows()));
    w.i32(static_cast<std::int32_t>(m.cols()));
    w.f32s(m.data(), static_cast<std::size_t>(m.size()));
}

Eigen::MatrixXf read_matrix(Reader& r, const std::string& what, Eigen::Index rows, Eigen::Index cols) {
    const int nr = r.i32(what + " rows"), nc = r.i32(what + " columns");
    if (nr != rows || nc != cols)
        r.fail(what + ": " + std::to_string(nr) + "x" + std::to_string(nc) + ", expected " + std::to_string(rows) + "x" +
               std::to_string(cols));
    Eigen::MatrixXf m(rows, cols);
    r.f32s(m.data(), static_cast<std::uint64_t>(m.size()), what);
    return m;
}

}  // namespace

std::vector<std::uint8_t> serialize_bundle(const ModelBundle& b) {
    Writer w;
    w.str(b.name);
    w.str(b.created);
    w.str(b.wfm_text);
    w.str(b.aus);
    w.f64s(b.shape.sigma);
    w.f64s(b.shape.asym);
    const Eigen::VectorXd mp = b.mean_params.to_vector();
    w.f64s(std::vector<double>(mp.data(), mp.data() + mp.size()));
    w.f64(b.steps.rotation_deg);
    w.f64(b.steps.scale_rel);
    w.f64(b.steps.translation_rel);
    w.f64(b.steps.au);
    w.i32(b.steps.steps);
    w.u32(static_cast<std::uint32_t>(b.views.size()));
    for (std::size_t i = 0; i < b.views.size(); ++i) {
        const ViewModel& v = b.views[i];
        w.f64(v.spec.yaw);
        w.f64(v.spec.yaw_min);
        w.f64(v.spec.yaw_max);
        w.i32(v.face_options.crop_top);
        w.u8(v.face_options.component_sensitive ? 1 : 0);
        w.u8(v.face_options.fill_eye_openings ? 1 : 0);
        w.f64(v.face_options.min_facing);
        w.i32(v.lut.width());
        w.i32(v.lut.height());
        w.i32(v.lut.pixel_count());
        const cv::Mat mask = v.face.mask();
        w.u64(static_cast<std::uint64_t>(mask.total()));
        for (int y = 0; y < mask.rows; ++y)
            for (int x = 0; x < mask.cols; ++x) w.u8(mask.at<std::uint8_t>(y, x) ? 1 : 0);
        w.i32(v.texture.mode_count());
        w.f32s(v.texture.mean.data(), static_cast<std::size_t>(v.texture.mean.size()));
        write_matrix(w, v.texture.modes);
        w.f32s(v.texture.variances.data(), static_cast<std::size_t>(v.texture.variances.size()));
        w.f64(v.texture.variance_explained);
        w.f64(v.texture.total_variance);
        write_matrix(w, v.gradient);
        write_matrix(w, v.update);
        w.f64(v.cx);
        w.f64(v.condition);
        w.i32(v.images);
        w.f64(v.train_residual);
        const QuantizedView& q = b.quantized.at(i);
        write_rows(w, q.mean);
        write_rows(w, q.modes_q);
        write_rows(w, q.update);
        w.f64s(q.xt_mean);
        w.f64s(q.u_mean);
        w.f64(q.mean_sq);
    }
    std::vector<std::uint8_t> payload = std::move(w.bytes());
    Writer h;
    h.u32(kBundleMagic);
    h.u32(kBundleVersion);
    h.u64(payload.size());
    h.u32(static_cast<std::uint32_t>(crc32(0L, payload.data(), static_cast<uInt>(payload.size()))));
    std::vector<std::uint8_t> out = std::move(h.bytes());
    out.insert(out.end(), payload.begin(), payload.end());
    return out;
}

void save_bundle(const std::filesystem::path& path, const ModelBundle& bundle) {
    const std::vector<std::uint8_t> bytes = serialize_bundle(bundle);
    std::filesystem::path tmp = path;
    tmp += ".tmp";
    {
        std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
        if (!f) throw InputError(path.string(), 0, "cannot create the model bundle");
        f.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
        if (!f) throw InputError(path.string(), 0, "write failed (disk full?)");
    }
    std::filesystem::rename(tmp, path);
}

ModelBundle parse_bundle(const std::vector<std::uint8_t>& bytes, const std::string& source) {
    if (bytes.size() < kHeaderBytes) throw InputError(source, 0, "not a facecap model bundle: only " + std::to_string(bytes.size()) + " bytes");
    Reader h(bytes.data(), kHeaderBytes, source);
    const std::uint32_t magic = h.u32("magic");
    if (magic != kBundleMagic) throw InputError(source, 0, "not a facecap model bundle (bad magic)");
    const std::uint32_t version = h.u32("version");
    if (version != kBundleVersion)
        throw InputError(source, 0, "bundle version " + std::to_string(version) + " is not supported (this build reads " +
                                        std::to_string(kBundleVersion) + ")");
    const std::uint64_t size = h.u64("payload size");
    const std::uint32_t crc = h.u32("crc");
    if (size != bytes.size() - kHeaderBytes)
        throw InputError(source, 0, "truncated or padded: header says " + std::to_string(size) + " payload bytes, file has " +
                                        std::to_string(bytes.size() - kHeaderBytes));
    const std::uint8_t* payload = bytes.data() + kHeaderBytes;
    if (static_cast<std::uint32_t>(crc32(0L, payload, static_cast<uInt>(size))) != crc)
        throw InputError(source, 0, "CRC-32 mismatch: the bundle is corrupt");

    Reader r(payload, size, source);
    ModelBundle b;
    b.name = r.str("name");
    b.created = r.str("created");
    b.wfm_text = r.str("geometry");
    b.model = CandideModel::parse(b.wfm_text, source + " (embedded geometry)");
    b.aus = r.str("animation units");
    try {
        b.selection = AuSelection::parse(b.model, b.aus);
    } catch (const std::invalid_argument& e) {
        r.fail(e.what());
    }
    b.shape.sigma = r.f64s("shape units", b.model.shape_units.size());
    b.shape.asym = r.f64s("asymmetric terms", asymmetric_term_names().size());
    const int d = FaceParams::kPoseDims + b.selection.size();
    const std::vector<double> mp = r.f64s("mean parameters", static_cast<std::uint64_t>(d));
    b.mean_params = FaceParams::from_vector(Eigen::Map<const Eigen::VectorXd>(mp.data(), d));
    b.steps.rotation_deg = r.f64("steps");
    b.steps.scale_rel = r.f64("steps");
    b.steps.translation_rel = r.f64("steps");
    b.steps.au = r.f64("steps");
    b.steps.steps = r.i32("steps");
    const std::uint32_t nviews = r.u32("view count");
    if (nviews == 0 || nviews > 8) r.fail("view count " + std::to_string(nviews) + " is outside 1..8");
    for (std::uint32_t i = 0; i < nviews; ++i) {
        const std::string vw = "view " + std::to_string(i);
        ViewModel v;
        v.spec.yaw = r.f64(vw);
        v.spec.yaw_min = r.f64(vw);
        v.spec.yaw_max = r.f64(vw);
        v.face_options.crop_top = r.i32(vw + " crop");
        v.face_options.component_sensitive = r.u8(vw + " component flag") != 0;
        v.face_options.fill_eye_openings = r.u8(vw + " eye-opening flag") != 0;
        v.face_options.min_facing = r.f64(vw + " facing limit");
        if (v.face_options.crop_top < 0 || v.face_options.crop_top > 40) r.fail(vw + ": implausible crop");
        v.face = v.spec.yaw == 0 ? NormalizedFace::frontal(b.model, v.face_options)
                                 : NormalizedFace::view(b.model, v.spec.yaw, v.face_options);
        v.lut = BaryLut::build(v.face);
        const int w = r.i32(vw + " width"), hgt = r.i32(vw + " height"), pixels = r.i32(vw + " pixels");
        if (w != v.lut.width() || hgt != v.lut.height() || pixels != v.lut.pixel_count())
            r.fail(vw + ": normalised face " + std::to_string(w) + "x" + std::to_string(hgt) + "/" + std::to_string(pixels) +
                   " px does not match the geometry's " + std::to_string(v.lut.width()) + "x" +
                   std::to_string(v.lut.height()) + "/" + std::to_string(v.lut.pixel_count()));
        const std::uint64_t mask_n = r.u64(vw + " mask size");
        const cv::Mat mask = v.face.mask();
        if (mask_n != mask.total()) r.fail(vw + ": mask size mismatch");
        for (int y = 0; y < mask.rows; ++y)
            for (int x = 0; x < mask.cols; ++x)
                if ((r.u8(vw + " mask") != 0) != (mask.at<std::uint8_t>(y, x) != 0)) r.fail(vw + ": mask differs from the geometry's");
        const int modes = r.i32(vw + " modes");
        if (modes < 1 || modes > pixels) r.fail(vw + ": " + std::to_string(modes) + " texture modes");
        v.texture.mean.resize(pixels);
        r.f32s(v.texture.mean.data(), static_cast<std::uint64_t>(pixels), vw + " mean texture");
        v.texture.modes = read_matrix(r, vw + " eigenfaces", pixels, modes);
        v.texture.variances.resize(modes);
        r.f32s(v.texture.variances.data(), static_cast<std::uint64_t>(modes), vw + " variances");
        v.texture.variance_explained = r.f64(vw);
        v.texture.total_variance = r.f64(vw);
        v.gradient = read_matrix(r, vw + " gradient matrix", pixels, d);
        v.update = read_matrix(r, vw + " update matrix", d, pixels);
        v.cx = r.f64(vw + " cx");
        v.condition = r.f64(vw + " condition");
        v.images = r.i32(vw + " images");
        v.train_residual = r.f64(vw + " training residual");
        if (!(v.train_residual > 0)) r.fail(vw + ": training residual must be positive");
        QuantizedView q;
        q.pixels = pixels;
        q.modes = modes;
        q.params = d;
        q.mean = read_rows(r, vw + " quantised mean", 1, pixels);
        q.modes_q = read_rows(r, vw + " quantised eigenfaces", modes, pixels);
        q.update = read_rows(r, vw + " quantised update matrix", d, pixels);
        q.xt_mean = r.f64s(vw + " X^T mean", static_cast<std::uint64_t>(modes));
        q.u_mean = r.f64s(vw + " U' mean", static_cast<std::uint64_t>(d));
        q.mean_sq = r.f64(vw + " mean norm");
        b.views.push_back(std::move(v));
        b.quantized.push_back(std::move(q));
    }
    if (!r.done()) r.fail("unexpected bytes after the last view");
    return b;
}

ModelBundle train_bundle(const std::string& wfm_text, const std::string& aus, const PersonShape& shape,
                         const std::vector<TrainingSample>& samples, const BundleOptions& options) {
    ModelBundle b;
    b.name = options.name;
    b.created = options.created;
    b.wfm_text = wfm_text;
    b.model = CandideModel::parse(wfm_text, "geometry");
    b.aus = aus;
    b.selection = AuSelection::parse(b.model, aus);
    b.shape = shape;
    if (samples.empty()) throw std::invalid_argument("train_bundle: no training samples");
    Eigen::VectorXd mean = Eigen::VectorXd::Zero(FaceParams::kPoseDims + b.selection.size());
    for (const auto& s : samples) mean += s.params.to_vector();
    b.mean_params = FaceParams::from_vector(mean / static_cast<double>(samples.size()));
    TrainOptions topt = options.train;
    topt.aus = b.selection;
    b.steps = topt.steps;
    for (double yaw : options.views) {
        b.views.push_back(train_view(b.model, samples, ViewSpec::for_yaw(yaw), options.face, topt));
        b.quantized.push_back(quantize_view(b.views.back()));
    }
    return b;
}

ModelBundle load_bundle(const std::filesystem::path& path) {
    std::ifstream f(path, std::ios::binary);
    if (!f) throw InputError(path.string(), 0, "cannot open the model bundle");
    std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    return parse_bundle(bytes, path.string());
}

}  // namespace facecap::tracker
