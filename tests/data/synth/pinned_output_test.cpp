// SPDX-License-Identifier: MIT
// The default generator's output, pinned: every option added to `gmf synth` since (photo
// textures, per-scene randomisation, per-fragment lighting) must leave it bit for bit as it was
// when off, so that datasets and the calibration in docs/synth.md stay reproducible. PNGs enter
// the checksum as decoded pixels (their compressed bytes depend on the zlib build); every other
// file as its bytes.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "gmf/data/synth/generator.hpp"
#include "gmf/io/image.hpp"
#include "test_data.hpp"
#include "synth_options.hpp"

namespace fs = std::filesystem;

namespace {

std::uint64_t fnv1a(std::uint64_t h, const void* data, std::size_t n) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 0x100000001B3ULL;
    return h;
}

std::uint64_t tree_checksum(const fs::path& root) {
    std::vector<fs::path> files;
    for (const auto& e : fs::recursive_directory_iterator(root))
        if (e.is_regular_file()) files.push_back(e.path());
    std::sort(files.begin(), files.end());
    std::uint64_t h = 0xCBF29CE484222325ULL;
    for (const fs::path& f : files) {
        const std::string rel = fs::relative(f, root).generic_string();
        h = fnv1a(h, rel.data(), rel.size());
        const std::string name = f.filename().string();
        if (name.size() > 10 && name.compare(name.size() - 10, 10, ".depth.png") == 0) {
            const gmf::DepthImage d = gmf::io::read_depth_png(f);
            h = fnv1a(h, d.data.data(), d.data.size() * sizeof(float));
        } else if (f.extension() == ".png") {
            const gmf::ColorImage c = gmf::io::read_color_image(f);
            h = fnv1a(h, c.data.data(), c.data.size());
        } else {
            std::ifstream in(f, std::ios::binary);
            std::ostringstream ss;
            ss << in.rdbuf();
            const std::string bytes = ss.str();
            h = fnv1a(h, bytes.data(), bytes.size());
        }
    }
    return h;
}

}  // namespace

TEST(SynthPinnedOutput, DefaultOptionsGiveTheSameFilesAsBeforeThePhotoAndRandomizeOptions) {
    const gmf::data::SynthOptions o = gmf::test::small_synth(3, 4, 2, 128, 96, 3, 2);
    const fs::path root = gmf::test::scratch_dir() / "synth";
    gmf::data::generate_synthetic_dataset(root, o, false);
    // Recorded at commit 924f913 (before the options existed). A deliberate change of the
    // default generator updates this number and says so in docs/synth.md.
    constexpr std::uint64_t kPinned = 0xdc7a71e5bdd7681dULL;
    const std::uint64_t got = tree_checksum(root);
    EXPECT_EQ(got, kPinned) << std::hex << "checksum 0x" << got;
}
