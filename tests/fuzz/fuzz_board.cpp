// libFuzzer target: the board file loader (YAML parse, keys, types, ranges, ${VAR} expansion), through
// load_board on a real file as facecapd reads it. Only BoardError may escape.
#include "facecap/board/config.hpp"
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const auto path = facecap::fuzz::write_file("board.yaml", facecap::fuzz::as_text(data, size));
    try {
        (void)facecap::board::load_board(path, {}, [](std::string_view name) -> std::optional<std::string> {
            if (name == "HOME") return std::string("/home/unit");
            return std::nullopt;
        });
    } catch (const facecap::board::BoardError&) {
    }
    return 0;
}
