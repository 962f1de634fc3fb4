// The takes on a unit (facecap/session/catalog.hpp): listed oldest first with status, kind, frames, size and
// the fetched mark; marked fetched only when closed and named by a plain id; pruned oldest first, fetched
// takes only unless asked, never an open one, until the free-space goal is met.
#include <gtest/gtest.h>

#include <fstream>
#include <map>

#include "facecap/session/catalog.hpp"
#include "facecap/session/recorder.hpp"
#include "test_recorder_util.hpp"

using namespace facecap::session;
using facecap::Status;
using facecap::test::ScratchDir;
using facecap::test::test_info;
using facecap::test::test_row;
namespace fs = std::filesystem;

namespace {

// A closed take of `frames` rows started at `start_s` seconds after the test info's start.
std::string closed_take(const fs::path& root, int start_s, int frames) {
    SessionInfo info = test_info();
    info.start_real_ns += std::int64_t{start_s} * 1'000'000'000;
    SessionRecorder rec = SessionRecorder::open_new(root, info);
    for (int i = 0; i < frames; ++i) rec.append(test_row(static_cast<std::uint64_t>(i)));
    rec.close();
    return rec.id();
}

// A take a crash left open (its manifest says so).
std::string open_take(const fs::path& root, const std::string& id) {
    fs::create_directories(root / id);
    std::ofstream(root / id / "manifest.yaml") << "format: 1\nsession_id: \"" << id << "\"\nstatus: open\n# end\n";
    return id;
}

}  // namespace

TEST(SessionCatalog, ListsTakesOldestFirstWithStatusFramesSizeAndFetched) {
    ScratchDir tmp("catalog_list");
    const std::string a = closed_take(tmp.path(), 0, 12), b = closed_take(tmp.path(), 60, 3);
    const std::string c = open_take(tmp.path(), "hmc01_29991231T000000Z_0001");
    fs::create_directories(tmp.path() / "not-a-take");  // no manifest, no rows: not listed
    const auto takes = list_takes(tmp.path());
    ASSERT_EQ(takes.size(), 3u);
    EXPECT_EQ(takes[0].id, a);
    EXPECT_EQ(takes[1].id, b);
    EXPECT_EQ(takes[2].id, c);
    EXPECT_EQ(takes[0].status, "closed");
    EXPECT_EQ(takes[0].kind, "track");
    EXPECT_EQ(takes[0].frames, 12u);
    EXPECT_EQ(takes[1].frames, 3u);
    EXPECT_EQ(takes[2].status, "open");
    EXPECT_EQ(takes[2].frames, 0u);
    EXPECT_GT(takes[0].bytes, takes[1].bytes);
    for (const auto& t : takes) EXPECT_FALSE(t.fetched) << t.id;
    EXPECT_TRUE(list_takes(tmp.path() / "absent").empty());
}

TEST(SessionCatalog, MarkFetchedNeedsAClosedTakeNamedByItsId) {
    ScratchDir tmp("catalog_mark");
    const std::string a = closed_take(tmp.path(), 0, 2);
    const std::string open = open_take(tmp.path(), "hmc01_29991231T000000Z_0001");
    const Status ok = mark_fetched(tmp.path(), a);
    EXPECT_TRUE(ok) << ok.error();
    EXPECT_TRUE(list_takes(tmp.path())[0].fetched);
    const Status still_open = mark_fetched(tmp.path(), open);
    EXPECT_FALSE(still_open);
    EXPECT_NE(still_open.error().find("still open"), std::string::npos) << still_open.error();
    for (const std::string& bad : std::vector<std::string>{"", "..", "../" + a, a + "/x"}) {
        const Status s = mark_fetched(tmp.path(), bad);
        EXPECT_FALSE(s) << bad;
    }
    const Status unknown = mark_fetched(tmp.path(), "hmc01_20000101T000000Z_0001");
    EXPECT_NE(unknown.error().find("no session"), std::string::npos) << unknown.error();
}

TEST(SessionCatalog, PruneRemovesTheOldestFetchedTakesUntilTheGoalAndNothingElse) {
    ScratchDir tmp("catalog_prune");
    const std::string t0 = closed_take(tmp.path(), 0, 5), t1 = closed_take(tmp.path(), 60, 5),
                      t2 = closed_take(tmp.path(), 120, 5), t3 = closed_take(tmp.path(), 180, 5);
    const std::string open = open_take(tmp.path(), "hmc01_19990101T000000Z_0001");  // the oldest name
    for (const auto& id : {t0, t1, t3}) ASSERT_TRUE(mark_fetched(tmp.path(), id));
    const std::uint64_t take_bytes = list_takes(tmp.path())[1].bytes;
    // Free space: a base plus what was removed (a stand-in for statvfs).
    const std::uint64_t base = 1000;
    auto free_now = [&] {
        std::uint64_t present = 0;
        for (const auto& t : list_takes(tmp.path())) present += t.status == "open" ? 0 : t.bytes;
        return base + 4 * take_bytes - present;
    };

    // A goal met by removing one take: the oldest fetched one (t0), not the open one.
    auto lines = prune_takes(tmp.path(), {base + take_bytes, false}, free_now);
    ASSERT_EQ(lines.size(), 1u);
    EXPECT_NE(lines[0].find("removed " + t0), std::string::npos) << lines[0];
    EXPECT_FALSE(fs::exists(tmp.path() / t0));
    EXPECT_TRUE(fs::exists(tmp.path() / open));

    // An unreachable goal: every fetched take goes (t1, t3), t2 (not fetched) and the open take stay.
    lines = prune_takes(tmp.path(), {base + 100 * take_bytes, false}, free_now);
    ASSERT_EQ(lines.size(), 3u);
    EXPECT_NE(lines[0].find("removed " + t1), std::string::npos);
    EXPECT_NE(lines[1].find("removed " + t3), std::string::npos);
    EXPECT_NE(lines[2].find("were not fetched"), std::string::npos) << lines[2];
    EXPECT_TRUE(fs::exists(tmp.path() / t2));

    // Asked to: the take never fetched goes too; the open one never.
    lines = prune_takes(tmp.path(), {base + 100 * take_bytes, true}, free_now);
    EXPECT_NE(lines[0].find("removed " + t2 + " "), std::string::npos) << lines[0];
    EXPECT_NE(lines[0].find("not fetched"), std::string::npos) << lines[0];
    EXPECT_TRUE(fs::exists(tmp.path() / open));

    // No goal: nothing.
    EXPECT_TRUE(prune_takes(tmp.path(), {0, true}, free_now).empty());
}
