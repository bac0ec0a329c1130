// SPDX-License-Identifier: MIT
#include "gmf/data/image_perturbation.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <numeric>
#include <string_view>
#include <vector>

#include "gmf/core/error.hpp"
#include "gmf/io/detail/text.hpp"

namespace gmf::data {

namespace {

using io::detail::format_double;

constexpr double kMaxFactor = 10.0;  // past ×10 every level but 0 saturates: surely a typo
constexpr double kPi = 3.14159265358979323846;

constexpr const char* kForms =
    "expected none, even[:MIN-MAX], uneven[:MIN-MAX], random[:AMPLITUDE], salt[:FRACTION] or "
    "gaussian[:SIGMA], e.g. even:0.3-1.8, random:25, salt:0.05, gaussian:15";

bool is_brightness(PerturbationKind k) {
    return k == PerturbationKind::even_brightness || k == PerturbationKind::uneven_brightness;
}

const char* kind_name(PerturbationKind k) {
    switch (k) {
        case PerturbationKind::none:
            return "none";
        case PerturbationKind::even_brightness:
            return "even";
        case PerturbationKind::uneven_brightness:
            return "uneven";
        case PerturbationKind::random_noise:
            return "random";
        case PerturbationKind::salt_noise:
            return "salt";
        case PerturbationKind::gaussian_noise:
            return "gaussian";
    }
    return "?";
}

// Round half up and clamp to [0, 255]; NaN cannot occur (finite inputs, validated factors).
std::uint8_t to_level(double v) {
    if (!(v > 0.0)) return 0;
    if (v >= 254.5) return 255;
    return static_cast<std::uint8_t>(v + 0.5);
}

// Throws unless `image` has pixels and a buffer of exactly width·height·3 bytes.
void check_image(const ColorImage& image, const std::string& what) {
    const std::string size = std::to_string(image.width) + "x" + std::to_string(image.height);
    if (image.width <= 0 || image.height <= 0)
        throw InvalidArgument(what + " has no pixels (" + size + ")");
    const std::size_t expected = std::size_t(image.width) * std::size_t(image.height) * 3;
    if (image.data.size() != expected) {
        throw InvalidArgument(what + " is " + size + " but holds " +
                              std::to_string(image.data.size()) + " bytes of data, not the " +
                              std::to_string(expected) + " of 8-bit RGB");
    }
}

void apply_even(ColorImage* im, Rng& rng, const ImagePerturbation& p) {
    const double f = rng.uniform(p.min_factor, p.max_factor);
    for (auto& v : im->data) v = to_level(f * v);
}

void apply_uneven(ColorImage* im, Rng& rng, const ImagePerturbation& p) {
    const double theta = rng.uniform(0.0, 2.0 * kPi);
    const double f1 = rng.uniform(p.min_factor, p.max_factor);
    const double f2 = rng.uniform(p.min_factor, p.max_factor);
    const double c = std::cos(theta), s = std::sin(theta);
    // Projections of the pixel centres on the direction; the extremes lie at two opposite corners.
    const double w = im->width - 1, h = im->height - 1;
    const double lo = std::min(0.0, w * c) + std::min(0.0, h * s);
    const double span = std::abs(w * c) + std::abs(h * s);
    for (int y = 0; y < im->height; ++y) {
        for (int x = 0; x < im->width; ++x) {
            // A 1×1 image has no extent: take the mean factor.
            const double t = span > 0 ? (x * c + y * s - lo) / span : 0.5;
            const double f = f1 + (f2 - f1) * t;
            std::uint8_t* px = im->at(x, y);
            for (int k = 0; k < 3; ++k) px[k] = to_level(f * px[k]);
        }
    }
}

void apply_salt(ColorImage* im, Rng& rng, double fraction) {
    const std::size_t n = std::size_t(im->width) * std::size_t(im->height);
    const auto count = static_cast<std::size_t>(std::llround(fraction * double(n)));
    // Partial Fisher–Yates: the first `count` entries become a uniform sample without replacement.
    std::vector<std::size_t> index(n);
    std::iota(index.begin(), index.end(), std::size_t{0});
    for (std::size_t i = 0; i < count; ++i) {
        const std::size_t j = i + static_cast<std::size_t>(rng.index(n - i));
        std::swap(index[i], index[j]);
        std::uint8_t* px = &im->data[index[i] * 3];
        px[0] = px[1] = px[2] = 255;
    }
}

void perturb_checked(ColorImage* im, const ImagePerturbation& p, Rng& rng) {
    switch (p.kind) {
        case PerturbationKind::none:
            return;
        case PerturbationKind::even_brightness:
            apply_even(im, rng, p);
            return;
        case PerturbationKind::uneven_brightness:
            apply_uneven(im, rng, p);
            return;
        case PerturbationKind::random_noise:
            for (auto& v : im->data) v = to_level(v + rng.uniform(-p.amplitude, p.amplitude));
            return;
        case PerturbationKind::gaussian_noise:
            for (auto& v : im->data) v = to_level(v + p.amplitude * rng.normal());
            return;
        case PerturbationKind::salt_noise:
            apply_salt(im, rng, p.amplitude);
            return;
    }
}

// "A-B" with each side a number (exponents allowed: "1e-05-1.5" splits after "1e-05").
bool parse_interval(std::string_view text, double* a, double* b) {
    for (std::size_t i = 1; i < text.size(); ++i) {
        if (text[i] != '-' || text[i - 1] == 'e' || text[i - 1] == 'E') continue;
        return io::detail::parse_double(text.substr(0, i), a) &&
               io::detail::parse_double(text.substr(i + 1), b);
    }
    return false;
}

}  // namespace

void ImagePerturbation::validate() const {
    auto fail = [](const std::string& field, double value, const std::string& rule) {
        throw InvalidArgument("ImagePerturbation." + field + " = " + format_double(value) + ": " +
                              rule);
    };
    switch (kind) {
        case PerturbationKind::none:
            return;
        case PerturbationKind::even_brightness:
        case PerturbationKind::uneven_brightness:
            if (!(min_factor >= 0 && min_factor <= kMaxFactor))
                fail("min_factor", min_factor, "must be in [0, 10]");
            if (!(max_factor >= 0 && max_factor <= kMaxFactor))
                fail("max_factor", max_factor, "must be in [0, 10]");
            if (min_factor > max_factor) {
                fail("min_factor", min_factor,
                     "must be <= max_factor = " + format_double(max_factor));
            }
            return;
        case PerturbationKind::random_noise:
            if (!(amplitude > 0 && amplitude <= 255))
                fail("amplitude", amplitude,
                     "random noise's half-width must be in (0, 255] levels");
            return;
        case PerturbationKind::gaussian_noise:
            if (!(amplitude > 0 && amplitude <= 255))
                fail("amplitude", amplitude, "Gaussian noise's sigma must be in (0, 255] levels");
            return;
        case PerturbationKind::salt_noise:
            if (!(amplitude > 0 && amplitude <= 1))
                fail("amplitude", amplitude, "the salt fraction of pixels must be in (0, 1]");
            return;
    }
    throw InvalidArgument("ImagePerturbation.kind = " + std::to_string(static_cast<int>(kind)) +
                          ": not a PerturbationKind");
}

ImagePerturbation ImagePerturbation::defaults(PerturbationKind kind) {
    ImagePerturbation p;
    p.kind = kind;
    if (kind == PerturbationKind::random_noise) p.amplitude = kDefaultRandomAmplitude;
    if (kind == PerturbationKind::gaussian_noise) p.amplitude = kDefaultGaussianSigma;
    if (kind == PerturbationKind::salt_noise) p.amplitude = kDefaultSaltFraction;
    return p;
}

ImagePerturbation ImagePerturbation::parse(const std::string& spec) {
    const std::string quoted = io::detail::quote(spec);
    auto fail = [&](const std::string& why) -> ImagePerturbation {
        throw InvalidArgument("image perturbation " + quoted + ": " + why + "; " + kForms);
    };
    const std::string_view text(spec);
    const std::size_t colon = text.find(':');
    const std::string_view name = text.substr(0, colon);
    const PerturbationKind kinds[] = {PerturbationKind::none,
                                      PerturbationKind::even_brightness,
                                      PerturbationKind::uneven_brightness,
                                      PerturbationKind::random_noise,
                                      PerturbationKind::salt_noise,
                                      PerturbationKind::gaussian_noise};
    const PerturbationKind* found =
        std::find_if(std::begin(kinds), std::end(kinds),
                     [&](PerturbationKind k) { return name == kind_name(k); });
    if (found == std::end(kinds)) return fail("unknown kind " + io::detail::quote(name));

    ImagePerturbation p = defaults(*found);
    if (colon != std::string_view::npos) {
        const std::string_view value = text.substr(colon + 1);
        if (p.kind == PerturbationKind::none) return fail("none takes no value");
        if (is_brightness(p.kind)) {
            if (!parse_interval(value, &p.min_factor, &p.max_factor))
                return fail(io::detail::quote(value) + " is not MIN-MAX (two numbers)");
        } else if (!io::detail::parse_double(value, &p.amplitude)) {
            return fail(io::detail::quote(value) + " is not a number");
        }
    }
    try {
        p.validate();
    } catch (const InvalidArgument& e) {
        return fail(e.what());
    }
    return p;
}

std::string ImagePerturbation::to_string() const {
    const std::string name = kind_name(kind);
    if (kind == PerturbationKind::none) return name;
    if (is_brightness(kind))
        return name + ":" + format_double(min_factor) + "-" + format_double(max_factor);
    return name + ":" + format_double(amplitude);
}

ColorImage perturb_image(const ColorImage& image, const ImagePerturbation& p, Rng& rng) {
    if (p.kind == PerturbationKind::none) return image;
    p.validate();
    check_image(image, "perturb_image: the image");
    ColorImage out = image;
    perturb_checked(&out, p, rng);
    return out;
}

void perturb_one_view(PairViews* views, const ImagePerturbation& p, int which, Rng& rng) {
    if (views == nullptr) throw InvalidArgument("perturb_one_view: views is null");
    if (which != 0 && which != 1) {
        throw InvalidArgument("perturb_one_view: which = " + std::to_string(which) +
                              ": must be 0 (source) or 1 (target)");
    }
    if (p.kind == PerturbationKind::none) return;
    p.validate();
    ColorImage& image = which == 0 ? views->src_image : views->tgt_image;
    const std::string& file = which == 0 ? views->src_name : views->tgt_name;
    check_image(image, std::string("perturb_one_view: the ") + (which == 0 ? "source" : "target") +
                           " image" + (file.empty() ? std::string() : " (" + file + ")"));
    perturb_checked(&image, p, rng);
}

}  // namespace gmf::data
