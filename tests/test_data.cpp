// SPDX-License-Identifier: MIT
#include "test_data.hpp"

#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>

#include <cstdlib>

namespace gmf::test {

namespace {
std::filesystem::path shared_root() {
    if (const char* env = std::getenv("GMF_SHARED_DIR")) return env;
    return GMF_SHARED_DIR;
}
}  // namespace

std::filesystem::path real_data(const std::string& rel) {
    return shared_root() / "data" / "real" / rel;
}

std::filesystem::path reference_data(const std::string& rel) {
    return shared_root() / "data" / "reference" / rel;
}

std::filesystem::path scratch_dir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::string name = info ? std::string(info->test_suite_name()) + "." + info->name() : "gmf";
    auto dir = std::filesystem::temp_directory_path() /
               ("gmf_test_" + std::to_string(::getpid()) + "_" + name);
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
    return dir;
}

std::string gmf_binary() { return GMF_BINARY; }

CliRun run_gmf(const std::string& verb, const std::string& args) {
    CliRun r;
    const std::string cmd = gmf_binary() + " " + verb + " " + args + " 2>&1";
    FILE* pipe = popen(cmd.c_str(), "r");
    if (!pipe) return r;
    std::array<char, 4096> buf{};
    while (fgets(buf.data(), buf.size(), pipe)) r.out += buf.data();
    const int status = pclose(pipe);
    r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    return r;
}

}  // namespace gmf::test
