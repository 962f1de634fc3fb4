// The model store (<models.dir>/<actor>.fcm) and the swappable tracking model.
#include "model_store.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <system_error>

#include "facecap/downstream/control_server.hpp"
#include "facecap/downstream/packet.hpp"
#include "facecap/tracker/model_name.hpp"

namespace facecap::daemon {

namespace fs = std::filesystem;

namespace {
std::int64_t mtime_ns(const fs::path& p) {
    std::error_code ec;
    const auto t = fs::last_write_time(p, ec);
    if (ec) return 0;
    const auto sys = std::chrono::file_clock::to_sys(t);
    return std::chrono::duration_cast<std::chrono::nanoseconds>(sys.time_since_epoch()).count();
}

std::string utc_text(std::int64_t ns) {
    const std::time_t s = static_cast<std::time_t>(ns / 1'000'000'000);
    std::tm tm{};
    gmtime_r(&s, &tm);
    char buf[40];
    std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
    return buf;
}

std::string file_crc32(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::uint32_t crc = 0;
    char buf[65536];
    while (in) {
        in.read(buf, sizeof buf);
        const auto n = in.gcount();
        if (n > 0) crc = downstream::crc32_ieee(buf, static_cast<std::size_t>(n), crc);
    }
    char out[16];
    std::snprintf(out, sizeof out, "%08x", static_cast<unsigned>(crc));
    return out;
}
}  // namespace

std::vector<ModelEntry> list_models(const fs::path& dir, std::vector<std::string>& notes, std::size_t limit) {
    std::vector<ModelEntry> out;
    std::error_code ec;
    if (!fs::is_directory(dir, ec)) {
        notes.push_back(dir.string() + ": no models folder");
        return out;
    }
    for (const auto& e : fs::directory_iterator(dir, ec)) {
        std::error_code fe;
        if (!e.is_regular_file(fe) || e.path().extension() != ".fcm") continue;
        const std::string name = e.path().stem().string();
        if (const Status name_ok = tracker::check_model_name(name); !name_ok) {
            notes.push_back(e.path().string() + ": not offered: " + name_ok.error());
            continue;
        }
        ModelEntry m;
        m.name = name;
        m.path = e.path();
        m.size = e.file_size(fe);
        m.mtime_ns = mtime_ns(e.path());
        out.push_back(std::move(m));
    }
    if (ec) notes.push_back(dir.string() + ": " + ec.message());
    std::sort(out.begin(), out.end(), [](const ModelEntry& a, const ModelEntry& b) { return a.name < b.name; });
    if (out.size() > limit) {
        for (std::size_t i = limit; i < out.size(); ++i)
            notes.push_back(out[i].path.string() + ": not offered: more than " + std::to_string(limit) + " models");
        out.resize(limit);
    }
    return out;
}

std::vector<std::pair<std::string, std::string>> describe_model(const std::string& name, const fs::path& path,
                                                                const tracker::ModelBundle& bundle) {
    std::error_code ec;
    const auto size = fs::file_size(path, ec);
    return {{"name", name},
            {"path", path.string()},
            {"size", ec ? std::string("0") : std::to_string(size)},
            {"crc32", file_crc32(path)},
            {"mtime", utc_text(mtime_ns(path))},
            {"bundle_name", bundle.name},
            {"created", bundle.created}};
}

std::shared_ptr<ModelSlot::Loaded> ModelSlot::load(const std::string& name, const fs::path& path,
                                                   const TrackingOptions& options) {
    auto l = std::make_shared<Loaded>();
    l->name = name;
    l->path = path;
    l->bundle = std::make_unique<tracker::ModelBundle>(tracker::load_bundle(path));
    l->stage = std::make_unique<TrackingStage>(*l->bundle, options);
    l->info = describe_model(name, path, *l->bundle);
    return l;
}

ModelSlot::ModelSlot(std::string name, const fs::path& path, TrackingOptions options)
    : options_(std::move(options)) {
    current_ = load(name, path, options_);
    startup_ = current_;
}

ModelSlot::ModelSlot(TrackingOptions options) : options_(std::move(options)) {}

bool ModelSlot::has_model() const {
    std::lock_guard lock(mu_);
    return current_ || pending_;
}

Status ModelSlot::select(const std::string& name, const fs::path& path) {
    if (Status name_ok = tracker::check_model_name(name); !name_ok) return name_ok;
    std::shared_ptr<Loaded> l;
    try {
        l = load(name, path, options_);
    } catch (const std::exception& e) {
        return Unexpected{"model '" + name + "' refused, the current model stays: " + e.what()};
    }
    std::lock_guard lock(mu_);
    pending_ = std::move(l);
    return {};
}

std::string ModelSlot::active_name() const {
    std::lock_guard lock(mu_);
    return pending_ ? pending_->name : current_ ? current_->name : std::string();
}

std::string ModelSlot::current_name() const {
    std::lock_guard lock(mu_);
    return current_ ? current_->name : std::string();
}

std::vector<double> ModelSlot::output_lag_frames() const {
    std::lock_guard lock(mu_);
    return current_ ? current_->stage->output_lag_frames() : std::vector<double>();
}

std::vector<std::string> ModelSlot::au_names() const {
    std::lock_guard lock(mu_);
    return current_ ? current_->stage->au_names() : std::vector<std::string>();
}

void ModelSlot::begin_take() {
    {
        std::lock_guard lock(mu_);
        if (pending_) current_ = std::move(pending_);
        pending_.reset();
    }
    if (current_) current_->stage->begin_take();
}

// The tracking thread is the only writer of current_ (in begin_take), so it reads it without the lock.
// Without a model (the Controller starts no tracking take then) a frame is left as it is: not tracked.
void ModelSlot::track(const cv::Mat& luma, session::FrameRow& row, std::vector<double>& params,
                      downstream::ParamPacket& packet) {
    if (current_) current_->stage->track(luma, row, params, packet);
}

void ModelSlot::fill_dropped(downstream::ParamPacket& packet) {
    if (current_) current_->stage->fill_dropped(packet);
}

std::string ModelSlot::init_note() const {
    return current_ ? current_->stage->init_note() : std::string();
}

std::string ModelSlot::model_path() const {
    std::lock_guard lock(mu_);
    return current_ ? current_->path.string() : std::string();
}

std::vector<std::pair<std::string, std::string>> ModelSlot::model_info() const {
    std::lock_guard lock(mu_);
    return current_ ? current_->info : std::vector<std::pair<std::string, std::string>>();
}

ModelCatalog::ModelCatalog(fs::path dir, ModelEntry startup, ModelSlot& slot)
    : dir_(std::move(dir)), startup_(std::move(startup)), slot_(slot) {}

std::vector<std::string> ModelCatalog::refresh() {
    std::vector<std::string> notes;
    std::vector<ModelEntry> found = list_models(dir_, notes, downstream::status_reg::kMaxModels);
    std::error_code ec;
    bool startup_listed = false;
    for (const auto& m : found)
        if (fs::equivalent(m.path, startup_.path, ec)) startup_listed = true;
    if (!startup_listed && !startup_.name.empty()) {
        found.erase(std::remove_if(found.begin(), found.end(),
                                   [&](const ModelEntry& m) { return m.name == startup_.name; }),
                    found.end());
        found.insert(found.begin(), startup_);
        if (found.size() > static_cast<std::size_t>(downstream::status_reg::kMaxModels)) found.pop_back();
    }
    std::lock_guard lock(mu_);
    entries_ = std::move(found);
    std::vector<std::string> fresh;
    for (auto& n : notes)
        if (seen_notes_.insert(n).second) fresh.push_back(n);
    return fresh;
}

std::vector<ModelEntry> ModelCatalog::entries() const {
    std::lock_guard lock(mu_);
    return entries_;
}

std::vector<std::string> ModelCatalog::names() const {
    std::vector<std::string> out;
    for (const auto& e : entries()) out.push_back(e.name);
    return out;
}

int ModelCatalog::active_index() const {
    const std::string active = slot_.active_name();
    const auto e = entries();
    for (std::size_t i = 0; i < e.size(); ++i)
        if (e[i].name == active) return static_cast<int>(i);
    return -1;
}

Status ModelCatalog::select(const std::string& name) {
    if (Status name_ok = tracker::check_model_name(name); !name_ok) return name_ok;
    refresh();
    for (const auto& e : entries())
        if (e.name == name) return slot_.select(e.name, e.path);
    return Unexpected{"no model '" + name + "' in " + dir_.string() + " (see `models`)"};
}

Status ModelCatalog::select_index(int index) {
    const auto e = entries();
    if (index < 0 || static_cast<std::size_t>(index) >= e.size())
        return Unexpected{"model index " + std::to_string(index) + " is not offered"};
    return slot_.select(e[static_cast<std::size_t>(index)].name, e[static_cast<std::size_t>(index)].path);
}

}  // namespace facecap::daemon
