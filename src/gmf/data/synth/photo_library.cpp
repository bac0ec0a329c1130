// SPDX-License-Identifier: MIT
#include "gmf/data/synth/photo_library.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <mutex>
#include <string>
#include <system_error>

#include "gmf/core/error.hpp"
#include "gmf/io/image.hpp"

namespace gmf::data::synth {

namespace fs = std::filesystem;

namespace {

bool is_image_name(const fs::path& p) {
    std::string ext = p.extension().string();
    for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return ext == ".png" || ext == ".jpg" || ext == ".jpeg";
}

// Mirrored repeat of pixel index i into [0, n).
int mirror(std::int64_t i, int n) {
    const std::int64_t period = 2 * std::int64_t(n);
    std::int64_t k = i % period;
    if (k < 0) k += period;
    return int(k < n ? k : period - 1 - k);
}

}  // namespace

void PhotoLibraryOptions::validate() const {
    if (max_side < 8 || max_side > 8192)
        throw InvalidArgument("PhotoLibraryOptions.max_side = " + std::to_string(max_side) +
                              ": must be in [8, 8192]");
}

Eigen::Vector3f Photo::sample(double x, double y) const {
    // Texel centres sit at i + 0.5: shift so that the weights are those of the centres around.
    const double fx = x - 0.5, fy = y - 0.5;
    const double x0 = std::floor(fx), y0 = std::floor(fy);
    const float wx = float(fx - x0), wy = float(fy - y0);
    const auto ix = static_cast<std::int64_t>(x0), iy = static_cast<std::int64_t>(y0);
    const int xa = mirror(ix, image.width), xb = mirror(ix + 1, image.width);
    const int ya = mirror(iy, image.height), yb = mirror(iy + 1, image.height);
    auto px = [&](int u, int v) {
        const std::uint8_t* p = image.at(u, v);
        return Eigen::Vector3f(p[0], p[1], p[2]);
    };
    const Eigen::Vector3f top = px(xa, ya) + wx * (px(xb, ya) - px(xa, ya));
    const Eigen::Vector3f bottom = px(xa, yb) + wx * (px(xb, yb) - px(xa, yb));
    return (top + wy * (bottom - top)) / 255.0f;
}

ColorImage downscale_to_fit(const ColorImage& image, int max_side) {
    const int longest = std::max(image.width, image.height);
    if (longest <= max_side) return image;
    const int f = (longest + max_side - 1) / max_side;
    ColorImage out;
    out.width = std::max(1, image.width / f);
    out.height = std::max(1, image.height / f);
    out.data.assign(std::size_t(out.width) * out.height * 3, 0);
    const int fw = std::min(f, image.width), fh = std::min(f, image.height);
    const int n = fw * fh;
    for (int y = 0; y < out.height; ++y) {
        for (int x = 0; x < out.width; ++x) {
            int sum[3] = {0, 0, 0};
            for (int dy = 0; dy < fh; ++dy) {
                for (int dx = 0; dx < fw; ++dx) {
                    const std::uint8_t* p = image.at(x * f + dx, y * f + dy);
                    for (int c = 0; c < 3; ++c) sum[c] += p[c];
                }
            }
            std::uint8_t* q = out.at(x, y);
            for (int c = 0; c < 3; ++c) q[c] = std::uint8_t((sum[c] + n / 2) / n);
        }
    }
    return out;
}

std::vector<fs::path> list_photo_files(const std::vector<fs::path>& paths) {
    std::vector<fs::path> files;
    for (const fs::path& p : paths) {
        std::error_code ec;
        if (fs::is_directory(p, ec)) {
            std::vector<fs::path> found;
            for (const auto& e : fs::directory_iterator(p, ec)) {
                if (e.is_regular_file() && is_image_name(e.path())) found.push_back(e.path());
            }
            if (ec) throw IoError(p.string() + ": cannot list the photo folder: " + ec.message());
            if (found.empty())
                throw InvalidArgument(p.string() +
                                      ": photo folder holds no .png, .jpg or .jpeg file");
            std::sort(found.begin(), found.end());
            files.insert(files.end(), found.begin(), found.end());
        } else if (fs::is_regular_file(p, ec)) {
            files.push_back(p);
        } else {
            throw IoError(p.string() + ": photo file or folder not found");
        }
    }
    return files;
}

std::shared_ptr<const PhotoLibrary> PhotoLibrary::load(const std::vector<fs::path>& paths,
                                                       const PhotoLibraryOptions& options) {
    options.validate();
    auto library = std::make_shared<PhotoLibrary>();
    for (const fs::path& file : list_photo_files(paths)) {
        const ColorImage full = io::read_color_image(file);
        auto photo = std::make_shared<Photo>();
        photo->source = file.string();
        photo->source_width = full.width;
        photo->source_height = full.height;
        photo->image = downscale_to_fit(full, options.max_side);
        library->photos_.push_back(std::move(photo));
    }
    return library;
}

std::shared_ptr<const PhotoLibrary> PhotoLibrary::load_cached(const std::vector<fs::path>& paths,
                                                              const PhotoLibraryOptions& options) {
    static std::mutex mutex;
    static std::vector<fs::path> cached_paths;
    static int cached_side = 0;
    static std::shared_ptr<const PhotoLibrary> cached;
    const std::lock_guard<std::mutex> lock(mutex);
    if (!cached || cached_paths != paths || cached_side != options.max_side) {
        cached = load(paths, options);
        cached_paths = paths;
        cached_side = options.max_side;
    }
    return cached;
}

}  // namespace gmf::data::synth
