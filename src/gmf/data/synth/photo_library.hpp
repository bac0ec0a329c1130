// SPDX-License-Identifier: MIT
// Real photographs for the synthetic scenes' surfaces. Procedural patterns alone reward a colour
// model for recognising our own generator's textures; photographs (from Debian packages that ship
// them with a licence, docs/synth.md) carry the statistics of real surfaces. A library is decoded
// once per run, downscaled so that a few hundred photos stay within a few tens of MB, and shared
// read-only by every scene and thread.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "gmf/core/image.hpp"

namespace gmf::data::synth {

// Where scripts/install-deps puts photographs: Debian's mate-backgrounds, nature/ (12 JPEG
// photographs, GPL-2+; docs/synth.md lists them).
inline constexpr const char* kDebianPhotoDir = "/usr/share/backgrounds/mate/nature";

struct Photo {
    std::string source;  // the file it was read from
    int source_width = 0, source_height = 0;
    ColorImage image;  // downscaled

    // Bilinear RGB in [0, 1] at (x, y) in pixels of `image` (pixel i covers [i, i + 1)), the
    // photo repeated by mirroring so that a surface larger than the photo shows no seams.
    Eigen::Vector3f sample(double x, double y) const;
};

struct PhotoLibraryOptions {
    // Longest side kept, pixels. A synthetic camera pixel covers ~5 mm at 1.5 m while a photo is
    // mapped at 0.3-4 m a width, so ~320 px keeps the detail the images can show; larger photos
    // are box-averaged by an integer factor (which also keeps them from aliasing).
    int max_side = 320;

    void validate() const;
};

class PhotoLibrary {
   public:
    // Reads every file named and every .png/.jpg/.jpeg directly inside every folder named
    // (sorted by name, so the library's order, and hence the data, does not depend on the file
    // system). IoError for a path that does not exist, InvalidArgument for a folder without an
    // image, FormatError (naming the file) for an image that does not decode.
    static std::shared_ptr<const PhotoLibrary> load(const std::vector<std::filesystem::path>& paths,
                                                    const PhotoLibraryOptions& options = {});

    // load(), remembered: a second call with the same paths and options returns the library of
    // the first without decoding again (the most recent one is kept; thread-safe). For callers
    // that generate a dataset per scene, such as a training stream.
    static std::shared_ptr<const PhotoLibrary> load_cached(
        const std::vector<std::filesystem::path>& paths, const PhotoLibraryOptions& options = {});

    std::size_t size() const { return photos_.size(); }
    bool empty() const { return photos_.empty(); }
    const std::shared_ptr<const Photo>& operator[](std::size_t i) const { return photos_.at(i); }

   private:
    std::vector<std::shared_ptr<const Photo>> photos_;
};

// The files load() reads, in its order.
std::vector<std::filesystem::path> list_photo_files(
    const std::vector<std::filesystem::path>& paths);

// `image` box-averaged by the smallest integer factor that brings its longest side to at most
// max_side (the image itself when it already fits).
ColorImage downscale_to_fit(const ColorImage& image, int max_side);

}  // namespace gmf::data::synth
