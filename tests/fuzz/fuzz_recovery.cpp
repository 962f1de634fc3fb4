// libFuzzer target: start-up recovery of a damaged, unclosed session folder. The input holds the files
// (frames.csv, manifest.yaml, events.log, transports.csv, training/frames.csv, training/frames.y4m),
// separated by "\n--8<--\n" lines. Recovery must never throw, and must leave a folder it accepts as closed.
#include <cstdlib>

#include "facecap/session/recovery.hpp"
#include "facecap/session/rows_file.hpp"
#include "fuzz_util.hpp"

namespace fs = std::filesystem;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const fs::path root = facecap::fuzz::scratch_dir() / "sessions";
    fs::remove_all(root);
    const fs::path dir = root / "20240601-100000-hmc01-0001";
    fs::create_directories(dir / "training");
    static const char* kFiles[] = {"frames.csv",     "manifest.yaml",       "events.log",
                                   "transports.csv", "training/frames.csv", "training/frames.y4m"};
    const auto parts = facecap::fuzz::split_parts(facecap::fuzz::as_text(data, size), std::size(kFiles));
    for (std::size_t i = 0; i < parts.size(); ++i)
        facecap::fuzz::write_file("sessions/20240601-100000-hmc01-0001/" + std::string(kFiles[i]), parts[i]);
    const auto recovered = facecap::session::recover_sessions(root);
    if (recovered.size() > 1) std::abort();
    if (recovered.empty()) return 0;  // the manifest says closed: nothing to recover
    // The rows file left behind is clean: every line a valid row, counted as kept.
    facecap::session::RowsScan scan;
    const auto rows = facecap::session::read_rows_file(dir / "frames.csv", &scan);
    if (recovered[0].ok && (scan.bytes_dropped != 0 || rows.size() != recovered[0].rows_kept)) std::abort();
    // Closed now: a second start finds nothing to do.
    if (recovered[0].ok && !facecap::session::recover_sessions(root).empty()) std::abort();
    return 0;
}
