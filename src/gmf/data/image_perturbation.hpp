// SPDX-License-Identifier: MIT
// Seeded photometric perturbations of a colour image, for image augmentation and for the
// robustness study in the paper's Section IV ("Robustness to lighting condition" and "Robustness
// to noise", Tables 5 and 6; spec §7): an even or uneven brightness map, or random, salt or
// Gaussian noise, applied to ONE image of each pair. Torch-free, and the same seed gives the same
// image.
#pragma once

#include <string>

#include "gmf/core/image.hpp"
#include "gmf/core/pair_views.hpp"
#include "gmf/core/rng.hpp"

namespace gmf::data {

enum class PerturbationKind {
    none,               // the identity
    even_brightness,    // every pixel × one factor f ~ U[min_factor, max_factor]
    uneven_brightness,  // every pixel × a linear brightness map from f1 to f2 (see below)
    random_noise,       // + U(−amplitude, amplitude) per channel, independently
    salt_noise,         // a fraction `amplitude` of the pixels set to white (255, 255, 255)
    gaussian_noise,     // + N(0, amplitude²) per channel, independently
};

// Defaults of `amplitude` per kind (ImagePerturbation::defaults and the bare "random", "salt",
// "gaussian" specs). ±25 and σ = 15 levels are visible but leave the content recognisable; the
// paper does not give its levels.
constexpr double kDefaultRandomAmplitude = 25.0;  // 8-bit levels
constexpr double kDefaultGaussianSigma = 15.0;    // 8-bit levels
constexpr double kDefaultSaltFraction = 0.05;     // of the pixels

// What to do to an image. Values are 8-bit levels; results are rounded (half up) and clamped to
// [0, 255]. Fields the kind does not use are ignored (and not checked).
struct ImagePerturbation {
    PerturbationKind kind = PerturbationKind::none;
    // Brightness factors are drawn from U[min_factor, max_factor]; min = max fixes the factor.
    // The paper's intervals: [0.3, 1.8], [0.5, 1.5], [0.75, 1.25], [0.9, 1.1]. Both in [0, 10].
    double min_factor = 0.5;
    double max_factor = 1.5;
    // random: the half-width of the uniform noise, (0, 255] levels; gaussian: σ, (0, 255]
    // levels; salt: the fraction of pixels made white, (0, 1]. No default that suits all three,
    // so it is 0 (rejected by validate) until set: use defaults(kind) for ours.
    double amplitude = 0.0;

    // Throws InvalidArgument naming the field, its value and its domain.
    void validate() const;

    // `kind` with our defaults: factors [0.5, 1.5] and the kDefault* amplitude above.
    static ImagePerturbation defaults(PerturbationKind kind);

    // "none", "even[:MIN-MAX]", "uneven[:MIN-MAX]", "random[:AMPLITUDE]", "salt[:FRACTION]",
    // "gaussian[:SIGMA]", e.g. "even:0.3-1.8", "random:25", "salt:0.05", "gaussian:15"; a bare
    // name takes defaults(kind). The result is validated. Bad text throws InvalidArgument that
    // quotes it, says what is wrong and lists the forms.
    static ImagePerturbation parse(const std::string& spec);

    // The spec text; parse(to_string()) gives back the same kind and used fields bit for bit.
    std::string to_string() const;
};

// The perturbed copy of `image`. `none` returns it unchanged, draws nothing from `rng` and does not
// look at the image (so pairs without images pass the default path). Otherwise validates `p` and
// throws InvalidArgument for an image with no pixels or whose data is not width·height·3 bytes.
//
// Draws, in this order: even: f. Uneven: the direction θ ~ U[0, 2π), then f1, f2 ~ U[min, max].
// Random and Gaussian: one value per channel in row-major RGB order. Salt: the pixel indices.
//
// The paper "adds an even or uneven brightness map" (after its reference wu2015deep) but gives no
// formula; its intervals ([0.3, 1.8] …) read as factors, so both maps multiply. Uneven is our
// reading: a linear ramp, f1 at the image corner furthest back along direction θ, f2 at the corner
// furthest forward, linear in the pixel coordinates between them (one factor for all 3 channels).
// Salt sets exactly round(fraction · pixels) distinct pixels, drawn without replacement, rather
// than each pixel with probability `fraction`, so the asked fraction is what one image gets.
ColorImage perturb_image(const ColorImage& image, const ImagePerturbation& p, Rng& rng);

// The paper perturbs one image of the pair (Tables 5 and 6): which = 0 the source image,
// 1 the target image; the other is not touched. Throws InvalidArgument for a null `views`, another
// `which`, or (unless p is `none`) an unusable chosen image, naming the view and its file.
void perturb_one_view(PairViews* views, const ImagePerturbation& p, int which, Rng& rng);

}  // namespace gmf::data
