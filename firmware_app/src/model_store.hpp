// The unit's model store: <models.dir>/<actor>.fcm bundles, listed for Modbus and the control socket, and
// the tracking model that a selection swaps at the start of the next tracking take (docs/daemon.md).
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "facecap/expected.hpp"
#include "facecap/tracker/bundle.hpp"
#include "tracking_stage.hpp"

namespace facecap::daemon {

struct ModelEntry {
    std::string name;             // file stem: the actor
    std::filesystem::path path;   // <dir>/<name>.fcm
    std::uint64_t size = 0;
    std::int64_t mtime_ns = 0;    // file modification time (the deploy time), ns since 1970 UTC
};

// The *.fcm files of `dir` with valid names, sorted by name, at most `limit`; files left out (bad name,
// over the limit) are described in `notes`. A missing folder gives an empty list and a note.
std::vector<ModelEntry> list_models(const std::filesystem::path& dir, std::vector<std::string>& notes,
                                    std::size_t limit = 16);

// What the manifest says about a model: name, path, size, crc32 (8 hex digits of the file's CRC-32/IEEE),
// mtime (UTC ISO 8601), bundle_name, created (the bundle's own fields).
std::vector<std::pair<std::string, std::string>> describe_model(const std::string& name,
                                                                const std::filesystem::path& path,
                                                                const tracker::ModelBundle& bundle);

// A FrameProcessor holding the tracking model. select() loads and validates a bundle on the caller's
// thread (any thread); the tracking thread swaps to it at the next begin_take(), so a running take keeps
// its model. A bundle that does not load or cannot build a tracker is refused and the current model stays.
class ModelSlot final : public FrameProcessor {
  public:
    // Loads the start-up model (throws what load_bundle / TrackingStage throw).
    ModelSlot(std::string name, const std::filesystem::path& path, TrackingOptions options);
    // No model yet (a freshly installed unit): has_model() is false until select() succeeds; until then no
    // tracking take may begin (the Controller refuses them) and the accessors below answer empty.
    explicit ModelSlot(TrackingOptions options);

    // The model is used from the next tracking take; or the clear reason, and nothing changed. The name
    // follows tracker::check_model_name.
    Status select(const std::string& name, const std::filesystem::path& path);
    bool has_model() const;            // a model is loaded or selected: a tracking take can begin
    std::string active_name() const;   // the model the next take uses (the pending one once selected); "" none
    std::string current_name() const;  // the model of the running/last take; "" none
    // The start-up model's bundle; nullptr when the slot started without one.
    const tracker::ModelBundle* startup_bundle() const { return startup_ ? startup_->bundle.get() : nullptr; }
    std::vector<double> output_lag_frames() const;

    std::vector<std::string> au_names() const override;
    void begin_take() override;
    void track(const cv::Mat& luma, session::FrameRow& row, std::vector<double>& params,
               downstream::ParamPacket& packet) override;
    void fill_dropped(downstream::ParamPacket& packet) override;
    std::string init_note() const override;
    std::string model_path() const override;
    std::vector<std::pair<std::string, std::string>> model_info() const override;

  private:
    struct Loaded {
        std::string name;
        std::filesystem::path path;
        std::unique_ptr<tracker::ModelBundle> bundle;
        std::unique_ptr<TrackingStage> stage;
        std::vector<std::pair<std::string, std::string>> info;
    };
    static std::shared_ptr<Loaded> load(const std::string& name, const std::filesystem::path& path,
                                        const TrackingOptions& options);

    TrackingOptions options_;
    mutable std::mutex mu_;
    std::shared_ptr<Loaded> current_;  // written by begin_take (tracking thread), read under mu_ elsewhere
    std::shared_ptr<Loaded> pending_;
    std::shared_ptr<Loaded> startup_;  // kept alive for the error measure
};

// The models offered for selection: the start-up model plus <models.dir>/*.fcm (at most the Modbus
// register table's kMaxModels), rescanned on request; a selection goes to the ModelSlot. Thread-safe.
class ModelCatalog {
  public:
    // `startup`: the start-up model, offered even when it is not in `dir`; an empty name: none.
    ModelCatalog(std::filesystem::path dir, ModelEntry startup, ModelSlot& slot);

    // Rescans the folder; returns the notes (files not offered) that are new since the last scan.
    std::vector<std::string> refresh();
    std::vector<ModelEntry> entries() const;
    std::vector<std::string> names() const;
    int active_index() const;  // of the slot's active model, -1 when it is not offered
    std::string active_name() const { return slot_.active_name(); }
    // Or the reason: a bad name, an unknown model, a bundle that does not load.
    Status select(const std::string& name);
    Status select_index(int index);
    const std::filesystem::path& dir() const { return dir_; }

  private:
    std::filesystem::path dir_;
    ModelEntry startup_;
    ModelSlot& slot_;
    mutable std::mutex mu_;
    std::vector<ModelEntry> entries_;
    std::set<std::string> seen_notes_;
};

}  // namespace facecap::daemon
