// SPDX-License-Identifier: MIT
#include "gmf/io/atomic_file.hpp"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <string>

#include "test_data.hpp"

namespace gmf::io {
namespace {

namespace fs = std::filesystem;

// A pid that no process has: a child that has exited and been reaped.
long dead_pid() {
    const pid_t child = ::fork();
    if (child == 0) ::_exit(0);
    int status = 0;
    ::waitpid(child, &status, 0);
    return child;
}

// Issue 21 item 6: kill -9 during a write leaves "<name>.tmp.<pid>" behind.
TEST(AtomicFile, StaleTemporariesOfDeadProcessesAreRemovedOthersKept) {
    const fs::path dir = gmf::test::scratch_dir();
    fs::create_directories(dir / "sub");
    const std::string dead = std::to_string(dead_pid());
    const std::string self = std::to_string(::getpid());
    for (const fs::path& p :
         {dir / ("last.pt.tmp." + dead), dir / ("best.pt.tmp." + self), dir / "init.json.tmp.1",
          dir / "notes.tmp.x1", dir / "last.pt", dir / "sub" / ("pair.pt.tmp." + dead)}) {
        write_file_atomic(p, "bytes");
    }
    EXPECT_EQ(remove_stale_temporaries(dir), 1u);
    EXPECT_FALSE(fs::exists(dir / ("last.pt.tmp." + dead)));
    EXPECT_TRUE(fs::exists(dir / ("best.pt.tmp." + self)));  // this process is alive
    EXPECT_TRUE(fs::exists(dir / "init.json.tmp.1"));        // pid 1 always is
    EXPECT_TRUE(fs::exists(dir / "notes.tmp.x1"));           // not a pid
    EXPECT_TRUE(fs::exists(dir / "last.pt"));
    EXPECT_TRUE(fs::exists(dir / "sub" / ("pair.pt.tmp." + dead)));  // not recursive
    EXPECT_EQ(remove_stale_temporaries(dir, /*recursive=*/true), 1u);
    EXPECT_FALSE(fs::exists(dir / "sub" / ("pair.pt.tmp." + dead)));
    EXPECT_EQ(remove_stale_temporaries(dir / "absent"), 0u);
}

}  // namespace
}  // namespace gmf::io
