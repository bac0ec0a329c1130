// SPDX-License-Identifier: MIT
// Opens a report in headless Chromium (Debian's `chromium`; .ci/run installs it) the way a person
// would open the file, and reads back what the page itself found (report_check.js leaves it on
// <html data-report-check>), what the browser's console logged, and a screenshot. Tests skip with a
// clear message when no Chromium is installed; set GMF_CHROMIUM to use another binary.
#pragma once

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "gmf/core/image.hpp"
#include "gmf/io/atomic_file.hpp"
#include "gmf/io/image.hpp"

namespace gmf::test {

// The Chromium binary, or "" when none is installed.
inline std::string find_chromium() {
    if (const char* env = std::getenv("GMF_CHROMIUM"); env && *env) return env;
    for (const char* name : {"chromium", "chromium-browser", "google-chrome"}) {
        const std::string probe = std::string("command -v ") + name + " >/dev/null 2>&1";
        if (std::system(probe.c_str()) == 0) return name;
    }
    return {};
}

struct BrowserCheck {
    nlohmann::json page;      // the report's self-check: errors, images, broken_images, viewers...
    std::string console;      // the browser's console lines ("INFO:CONSOLE...")
    ColorImage screenshot;    // the top of the page at 1280 x 2400
    std::string failure;      // why the check could not run; empty when it ran
};

// Software WebGL (SwiftShader) so that the 3-D view draws without a GPU; a fresh profile per call so
// that parallel tests do not share one; no sandbox and no /dev/shm, which CI containers running
// as root with a small /dev/shm do not allow.
inline BrowserCheck open_in_browser(const std::string& chromium, const std::filesystem::path& html,
                                    const std::filesystem::path& work) {
    namespace fs = std::filesystem;
    BrowserCheck out;
    fs::create_directories(work);
    const std::string common = "timeout 120 " + chromium +
                               " --headless --no-sandbox --disable-dev-shm-usage "
                               "--use-angle=swiftshader --enable-unsafe-swiftshader "
                               "--hide-scrollbars --user-data-dir='" +
                               (work / "profile").string() + "' ";
    const std::string url = "'file://" + fs::absolute(html).string() + "'";
    const fs::path dom = work / "dom.html", log = work / "console.txt", png = work / "shot.png";
    const std::string dump = common + "--enable-logging=stderr --v=0 --virtual-time-budget=10000 " +
                             "--dump-dom " + url + " > '" + dom.string() + "' 2> '" + log.string() + "'";
    if (std::system(dump.c_str()) != 0) {
        out.failure = "chromium --dump-dom failed: " + dump;
        return out;
    }
    const std::string shot = common + "--window-size=1280,2400 --virtual-time-budget=10000 " +
                             "--screenshot='" + png.string() + "' " + url + " > /dev/null 2>&1";
    if (std::system(shot.c_str()) != 0 || !fs::exists(png)) {
        out.failure = "chromium --screenshot failed: " + shot;
        return out;
    }
    const std::string text = io::read_file(dom);
    const std::string key = "data-report-check=\"";
    const auto at = text.find(key);
    if (at == std::string::npos) {
        out.failure = "the page left no data-report-check: its self-check did not run";
        return out;
    }
    std::string value = text.substr(at + key.size(), text.find('"', at + key.size()) - at - key.size());
    for (const auto& [entity, c] : {std::pair<std::string, std::string>{"&quot;", "\""},
                                    {"&lt;", "<"}, {"&gt;", ">"}, {"&amp;", "&"}}) {
        for (auto p = value.find(entity); p != std::string::npos; p = value.find(entity, p + 1)) {
            value.replace(p, entity.size(), c);
        }
    }
    out.page = nlohmann::json::parse(value);
    std::istringstream lines(io::read_file(log));
    for (std::string line; std::getline(lines, line);) {
        if (line.find("CONSOLE") != std::string::npos) out.console += line + "\n";
    }
    out.screenshot = io::read_color_image(png);
    return out;
}

// The checks every report must pass in a browser: no script error (the page's own count and the
// console's), every image decoded, every 3-D view drew, and a screenshot that is not blank.
inline void expect_report_renders(const BrowserCheck& b, std::size_t min_images,
                                  std::size_t viewers) {
    ASSERT_EQ(b.failure, "");
    EXPECT_EQ(b.page["errors"].size(), 0u) << b.page.dump();
    EXPECT_EQ(b.console.find("Uncaught"), std::string::npos) << b.console;
    EXPECT_GE(b.page["images"].get<std::size_t>(), min_images) << b.page.dump();
    EXPECT_EQ(b.page["broken_images"].get<std::size_t>(), 0u) << b.page.dump();
    EXPECT_EQ(b.page["viewers"].get<std::size_t>(), viewers) << b.page.dump();
    EXPECT_EQ(b.page["viewers_drawn"].get<std::size_t>(), viewers) << b.page.dump();
    for (const auto& n : b.page["viewer_pixels"]) EXPECT_GT(n.get<std::size_t>(), 500u);
    ASSERT_GT(b.screenshot.width, 0);
    std::size_t dark = 0;  // text, table rules, the header bar
    for (std::size_t k = 0; k + 2 < b.screenshot.data.size(); k += 3) {
        dark += b.screenshot.data[k] < 100 && b.screenshot.data[k + 1] < 100 &&
                b.screenshot.data[k + 2] < 100;
    }
    EXPECT_GT(dark, 5000u) << "the screenshot is blank";
}

}  // namespace gmf::test
