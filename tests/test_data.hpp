// SPDX-License-Identifier: MIT
// Where tests find the shared real data (../shared from the project root, or $GMF_SHARED_DIR), and
// a scratch directory per test.
#pragma once

#include <filesystem>
#include <string>

namespace gmf::test {

// ../shared/data/real/<rel>; empty path when the shared folder is absent.
std::filesystem::path real_data(const std::string& rel);
std::filesystem::path reference_data(const std::string& rel);

// A fresh, empty directory under the system temp dir, unique to the running test.
std::filesystem::path scratch_dir();

// The path of the built `gmf` executable.
std::string gmf_binary();

// `gmf VERB ARGS` through the shell: its exit code (-1 when it did not exit normally) and its
// stdout + stderr.
struct CliRun {
    int code = -1;
    std::string out;
};
CliRun run_gmf(const std::string& verb, const std::string& args);

}  // namespace gmf::test

// Skips the test with a message naming the missing path.
#define GMF_REQUIRE_DATA(path)                                                          \
    do {                                                                                \
        if ((path).empty() || !std::filesystem::exists(path)) {                         \
            GTEST_SKIP() << "shared data not found: " << (path).string()                \
                         << " (tests read ../shared/data; set GMF_SHARED_DIR to move it)"; \
        }                                                                               \
    } while (0)
