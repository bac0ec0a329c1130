// SPDX-License-Identifier: MIT
// The map matches the house (issue 17): the README's Layout lists every area of src/gmf, in the
// order the includes follow. A file of src/gmf/<area> includes only its own area and the areas
// listed above it, so the README's order is the dependency order, checked on every build.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;

std::string read_text(const fs::path& p) {
    std::ifstream in(p);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
}

// The areas in the order the README's Layout block lists them ("src/gmf/<area>/ ..." lines).
std::vector<std::string> readme_areas(const fs::path& readme) {
    std::vector<std::string> areas;
    std::istringstream lines(read_text(readme));
    const std::regex entry(R"(^src/gmf/([a-z_]+)/\s)");
    std::smatch m;
    for (std::string line; std::getline(lines, line);) {
        if (std::regex_search(line, m, entry)) areas.push_back(m[1]);
    }
    return areas;
}

TEST(Layering, TheReadmeListsEveryAreaAndTheIncludesFollowItsOrder) {
    const fs::path root(GMF_SOURCE_DIR);
    const std::vector<std::string> areas = readme_areas(root / "README.md");
    ASSERT_GE(areas.size(), 5u) << "README.md: no Layout block of src/gmf/<area>/ lines found";

    std::set<std::string> folders;
    for (const auto& e : fs::directory_iterator(root / "src" / "gmf")) {
        if (e.is_directory()) folders.insert(e.path().filename().string());
    }
    EXPECT_EQ(folders, std::set<std::string>(areas.begin(), areas.end()))
        << "README.md's Layout and the folders of src/gmf differ";

    const auto rank = [&](const std::string& area) {
        return std::find(areas.begin(), areas.end(), area) - areas.begin();
    };
    // "gmf/<area>/file.hpp" and the umbrella "gmf/<area>.hpp".
    const std::regex include(R"re(#include "gmf/([a-z_]+)[/.])re");
    std::vector<std::string> upward;
    std::size_t files = 0;
    for (const auto& area : areas) {
        const fs::path dir = root / "src" / "gmf" / area;
        if (!fs::is_directory(dir)) continue;
        for (const auto& e : fs::recursive_directory_iterator(dir)) {
            const std::string ext = e.path().extension().string();
            if (!e.is_regular_file() || (ext != ".cpp" && ext != ".hpp")) continue;
            ++files;
            const std::string text = read_text(e.path());
            for (auto it = std::sregex_iterator(text.begin(), text.end(), include);
                 it != std::sregex_iterator(); ++it) {
                const std::string to = (*it)[1];
                if (to != area && rank(to) > rank(area)) {
                    upward.push_back(fs::relative(e.path(), root).string() + " includes gmf/" +
                                     to + " (listed below " + area + ")");
                }
            }
        }
    }
    EXPECT_GT(files, 100u);
    std::string list;
    for (const auto& u : upward) list += "\n  " + u;
    EXPECT_TRUE(upward.empty()) << upward.size() << " includes against README.md's order:" << list;
}

}  // namespace
