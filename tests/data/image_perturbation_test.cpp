// SPDX-License-Identifier: MIT
// The image perturbations on images whose answer is known: a uniform mid-grey image (so a noise's
// statistics and a brightness map read off directly), and a textured one for determinism.
#include "gmf/data/image_perturbation.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>

#include "gmf/core/error.hpp"

namespace data = gmf::data;
using data::ImagePerturbation;
using data::PerturbationKind;
using ::testing::HasSubstr;

namespace {

constexpr int kGrey = 128;

gmf::ColorImage grey(int w, int h, int level = kGrey) {
    gmf::ColorImage im;
    im.width = w;
    im.height = h;
    im.data.assign(std::size_t(w) * h * 3, static_cast<std::uint8_t>(level));
    return im;
}

// Every level 0..255 appears, channels differ.
gmf::ColorImage textured(int w, int h) {
    gmf::ColorImage im = grey(w, h);
    for (std::size_t i = 0; i < im.data.size(); ++i)
        im.data[i] = std::uint8_t((i * 37 + i / 7) % 256);
    return im;
}

ImagePerturbation make(PerturbationKind kind, double amplitude) {
    ImagePerturbation p = ImagePerturbation::defaults(kind);
    p.amplitude = amplitude;
    return p;
}

ImagePerturbation brightness(PerturbationKind kind, double lo, double hi) {
    ImagePerturbation p;
    p.kind = kind;
    p.min_factor = lo;
    p.max_factor = hi;
    return p;
}

struct Stats {
    double mean = 0, sigma = 0;
};

// Mean and standard deviation of (out − in) over every channel value.
Stats difference_stats(const gmf::ColorImage& in, const gmf::ColorImage& out) {
    double s = 0, s2 = 0;
    for (std::size_t i = 0; i < in.data.size(); ++i) {
        const double d = double(out.data[i]) - double(in.data[i]);
        s += d;
        s2 += d * d;
    }
    const double n = double(in.data.size());
    Stats st;
    st.mean = s / n;
    st.sigma = std::sqrt(s2 / n - st.mean * st.mean);
    return st;
}

std::string error_of(const std::string& spec) {
    try {
        ImagePerturbation::parse(spec);
    } catch (const gmf::InvalidArgument& e) {
        return e.what();
    }
    return "(no error)";
}

}  // namespace

TEST(ImagePerturbation, EvenWithFixedFactorHalvesMidGreyExactly) {
    gmf::Rng rng(1);
    const auto out = data::perturb_image(
        grey(40, 30), brightness(PerturbationKind::even_brightness, 0.5, 0.5), rng);
    ASSERT_EQ(out.width, 40);
    ASSERT_EQ(out.height, 30);
    for (std::uint8_t v : out.data) ASSERT_EQ(v, 64);
    // Rounds half up and clamps: 101 × 0.5 = 50.5 → 51; 200 × 1.5 = 300 → 255.
    EXPECT_EQ(data::perturb_image(grey(3, 2, 101),
                                  brightness(PerturbationKind::even_brightness, 0.5, 0.5), rng)
                  .data[0],
              51);
    EXPECT_EQ(data::perturb_image(grey(3, 2, 200),
                                  brightness(PerturbationKind::even_brightness, 1.5, 1.5), rng)
                  .data[0],
              255);
}

TEST(ImagePerturbation, EvenFactorStaysInTheInterval) {
    // The paper's widest interval [0.3, 1.8]: one factor per image, inside it, and varying.
    double lo = 10, hi = 0;
    for (std::uint64_t seed = 1; seed <= 50; ++seed) {
        gmf::Rng rng(seed);
        const auto out = data::perturb_image(
            grey(8, 8, 100), brightness(PerturbationKind::even_brightness, 0.3, 1.8), rng);
        ASSERT_TRUE(std::all_of(out.data.begin(), out.data.end(),
                                [&](std::uint8_t v) { return v == out.data[0]; }));
        lo = std::min(lo, out.data[0] / 100.0);
        hi = std::max(hi, out.data[0] / 100.0);
    }
    EXPECT_GE(lo, 0.3 - 0.005);
    EXPECT_LE(hi, 1.8 + 0.005);
    EXPECT_LT(lo, 0.5);  // 50 draws from U[0.3, 1.8] cover most of it
    EXPECT_GT(hi, 1.6);
}

TEST(ImagePerturbation, UnevenIsALinearRampBetweenTwoDrawnFactors) {
    const int w = 200, h = 150;
    const auto p = brightness(PerturbationKind::uneven_brightness, 0.5, 1.5);
    int ramps = 0;      // seeds whose corners must differ
    int quadrants = 0;  // bit per sign pattern of the ramp's direction: it must vary with the seed
    for (std::uint64_t seed = 1; seed <= 8; ++seed) {
        gmf::Rng rng(seed);
        const auto out = data::perturb_image(grey(w, h), p, rng);
        // The documented draws: θ, then f1 and f2.
        gmf::Rng replay(seed);
        const double theta = replay.uniform(0.0, 2.0 * M_PI);
        const double f1 = replay.uniform(0.5, 1.5), f2 = replay.uniform(0.5, 1.5);
        const double c = std::cos(theta), s = std::sin(theta);
        quadrants |= 1 << ((c > 0 ? 1 : 0) + (s > 0 ? 2 : 0));

        // f1 at the corner furthest back along θ, f2 at the opposite one (8-bit rounding).
        const int bx = c < 0 ? w - 1 : 0, by = s < 0 ? h - 1 : 0;
        EXPECT_NEAR(out.at(bx, by)[0], kGrey * f1, 0.5 + 1e-9) << "seed " << seed;
        EXPECT_NEAR(out.at(w - 1 - bx, h - 1 - by)[0], kGrey * f2, 0.5 + 1e-9) << "seed " << seed;
        // Opposite corners differ unless the two draws fell within a level of each other (seed 8
        // draws f1 = 1.105, f2 = 1.098: both corners 141).
        if (std::abs(f2 - f1) * kGrey > 1.0) {
            ++ramps;
            EXPECT_NE(out.at(bx, by)[0], out.at(w - 1 - bx, h - 1 - by)[0]) << "seed " << seed;
        }

        // Brightness: one factor for all channels; mean ratio (f1 + f2) / 2 in [min, max].
        double sum = 0;
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                const std::uint8_t* px = out.at(x, y);
                ASSERT_TRUE(px[0] == px[1] && px[1] == px[2]);
                sum += px[0];
            }
        const double ratio = sum / (double(w) * h * kGrey);
        EXPECT_GE(ratio, 0.5);
        EXPECT_LE(ratio, 1.5);
        EXPECT_NEAR(ratio, 0.5 * (f1 + f2), 0.002) << "seed " << seed;

        // Linear in (x, y): the least-squares plane leaves only the rounding (≤ 0.5 level).
        const double mx = (w - 1) / 2.0, my = (h - 1) / 2.0;
        double sxv = 0, syv = 0, sxx = 0, syy = 0;
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                const double v = out.at(x, y)[0];
                sxv += (x - mx) * v;
                syv += (y - my) * v;
                sxx += (x - mx) * (x - mx);
                syy += (y - my) * (y - my);
            }
        const double mean = sum / (double(w) * h), bx_ = sxv / sxx, by_ = syv / syy;
        double worst = 0;
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                const double fit = mean + bx_ * (x - mx) + by_ * (y - my);
                worst = std::max(worst, std::abs(out.at(x, y)[0] - fit));
            }
        EXPECT_LE(worst, 0.6) << "seed " << seed;
    }
    EXPECT_GE(ramps, 6);
    EXPECT_GE(__builtin_popcount(quadrants), 2);
}

TEST(ImagePerturbation, UnevenWithFixedFactorEqualsEven) {
    gmf::Rng a(3), b(3);
    const auto even = data::perturb_image(
        textured(31, 17), brightness(PerturbationKind::even_brightness, 0.7, 0.7), a);
    const auto uneven = data::perturb_image(
        textured(31, 17), brightness(PerturbationKind::uneven_brightness, 0.7, 0.7), b);
    EXPECT_EQ(even.data, uneven.data);
    EXPECT_EQ(data::perturb_image(grey(4, 4),
                                  brightness(PerturbationKind::uneven_brightness, 0.7, 0.7), a)
                  .data[0],
              90);  // 128 × 0.7 = 89.6
}

TEST(ImagePerturbation, GaussianNoiseHasTheAskedSigma) {
    const auto in = grey(200, 200);
    for (double sigma : {5.0, 15.0, 30.0}) {
        gmf::Rng rng(11);
        const auto out =
            data::perturb_image(in, make(PerturbationKind::gaussian_noise, sigma), rng);
        const Stats st = difference_stats(in, out);
        // 120 000 values: the estimate's own spread is ~0.2 %; rounding adds 1/12 level².
        EXPECT_NEAR(st.sigma, sigma, 0.02 * sigma) << "sigma " << sigma;
        EXPECT_NEAR(st.mean, 0.0, 0.2) << "sigma " << sigma;
    }
}

TEST(ImagePerturbation, RandomNoiseIsBoundedUniformAndPerChannel) {
    const auto in = grey(200, 200);
    const double a = 25;
    gmf::Rng rng(5);
    const auto out = data::perturb_image(in, make(PerturbationKind::random_noise, a), rng);
    int lo = 0, hi = 0, grey_pixels = 0;
    for (std::size_t i = 0; i < in.data.size(); ++i) {
        const int d = int(out.data[i]) - kGrey;
        lo = std::min(lo, d);
        hi = std::max(hi, d);
    }
    for (std::size_t i = 0; i < in.data.size(); i += 3)
        grey_pixels += out.data[i] == out.data[i + 1] && out.data[i + 1] == out.data[i + 2];
    EXPECT_EQ(lo, -25);
    EXPECT_EQ(hi, 25);
    const Stats st = difference_stats(in, out);
    EXPECT_NEAR(st.mean, 0.0, 0.2);                  // standard error 0.04
    EXPECT_NEAR(st.sigma, a / std::sqrt(3.0), 0.3);  // U(−a, a): a/√3 = 14.43
    EXPECT_LT(grey_pixels, 40000 / 100);             // independent channels: ~1/51² are grey
}

TEST(ImagePerturbation, SaltSetsTheAskedFractionOfPixelsWhite) {
    const auto in = grey(200, 200);
    for (double fraction : {0.01, 0.05, 0.3}) {
        gmf::Rng rng(9);
        const auto out = data::perturb_image(in, make(PerturbationKind::salt_noise, fraction), rng);
        int white = 0;
        for (std::size_t i = 0; i < out.data.size(); i += 3) {
            const std::uint8_t* px = &out.data[i];
            if (px[0] == 255 && px[1] == 255 && px[2] == 255) {
                ++white;
            } else {
                ASSERT_TRUE(px[0] == kGrey && px[1] == kGrey && px[2] == kGrey);
            }
        }
        EXPECT_NEAR(white / 40000.0, fraction, 0.01 * fraction) << "fraction " << fraction;
        EXPECT_EQ(white, std::lround(fraction * 40000));
    }
    gmf::Rng rng(2);
    const auto all = data::perturb_image(in, make(PerturbationKind::salt_noise, 1.0), rng);
    EXPECT_TRUE(
        std::all_of(all.data.begin(), all.data.end(), [](std::uint8_t v) { return v == 255; }));
}

TEST(ImagePerturbation, SameSeedSameImageOtherSeedOtherImage) {
    const auto in = textured(64, 48);
    for (const char* spec :
         {"even:0.3-1.8", "uneven:0.3-1.8", "random:25", "salt:0.05", "gaussian:15"}) {
        const auto p = ImagePerturbation::parse(spec);
        gmf::Rng a(42), b(42), c(43);
        const auto first = data::perturb_image(in, p, a);
        EXPECT_EQ(first.data, data::perturb_image(in, p, b).data) << spec;
        EXPECT_NE(first.data, data::perturb_image(in, p, c).data) << spec;
        EXPECT_NE(first.data, in.data) << spec;
    }
}

TEST(ImagePerturbation, NoneIsTheIdentityAndDrawsNothing) {
    const auto in = textured(10, 7);
    gmf::Rng rng(8), fresh(8);
    EXPECT_EQ(data::perturb_image(in, ImagePerturbation{}, rng).data, in.data);
    EXPECT_EQ(rng.next_u64(), fresh.next_u64());
    // A pair without images goes through the default path.
    EXPECT_TRUE(data::perturb_image(gmf::ColorImage{}, ImagePerturbation{}, rng).empty());
}

TEST(ImagePerturbation, RejectsUnusableImages) {
    gmf::Rng rng(1);
    const auto p = ImagePerturbation::parse("gaussian:15");
    try {
        data::perturb_image(gmf::ColorImage{}, p, rng);
        FAIL() << "empty image accepted";
    } catch (const gmf::InvalidArgument& e) {
        EXPECT_THAT(e.what(), HasSubstr("has no pixels (0x0)"));
    }
    auto bad = grey(4, 3);
    bad.data.resize(10);
    try {
        data::perturb_image(bad, p, rng);
        FAIL() << "short buffer accepted";
    } catch (const gmf::InvalidArgument& e) {
        EXPECT_THAT(e.what(), HasSubstr("is 4x3 but holds 10 bytes"));
        EXPECT_THAT(e.what(), HasSubstr("not the 36"));
    }
    ImagePerturbation unset;  // amplitude left at 0
    unset.kind = PerturbationKind::random_noise;
    try {
        data::perturb_image(grey(2, 2), unset, rng);
        FAIL() << "amplitude 0 accepted";
    } catch (const gmf::InvalidArgument& e) {
        EXPECT_THAT(e.what(), HasSubstr("ImagePerturbation.amplitude = 0"));
    }
}

TEST(ImagePerturbation, ParseAndToStringRoundTrip) {
    for (const char* spec : {"none", "even:0.3-1.8", "even:0.5-1.5", "uneven:0.75-1.25",
                             "uneven:0.9-1.1", "random:25", "salt:0.05", "gaussian:15"}) {
        EXPECT_EQ(ImagePerturbation::parse(spec).to_string(), spec);
    }
    const auto e = ImagePerturbation::parse("even:0.3-1.8");
    EXPECT_EQ(e.kind, PerturbationKind::even_brightness);
    EXPECT_EQ(e.min_factor, 0.3);
    EXPECT_EQ(e.max_factor, 1.8);
    // Bare names take the documented defaults.
    EXPECT_EQ(ImagePerturbation::parse("random").amplitude, data::kDefaultRandomAmplitude);
    EXPECT_EQ(ImagePerturbation::parse("salt").amplitude, data::kDefaultSaltFraction);
    EXPECT_EQ(ImagePerturbation::parse("gaussian").amplitude, data::kDefaultGaussianSigma);
    EXPECT_EQ(ImagePerturbation::parse("uneven").to_string(), "uneven:0.5-1.5");
    // Bit for bit, exponents included.
    ImagePerturbation p = brightness(PerturbationKind::uneven_brightness, 1e-5, 0.1 + 0.2);
    const auto q = ImagePerturbation::parse(p.to_string());
    EXPECT_EQ(q.min_factor, 1e-5);
    EXPECT_EQ(q.max_factor, 0.1 + 0.2);
    p = make(PerturbationKind::gaussian_noise, 1.0 / 3.0);
    EXPECT_EQ(ImagePerturbation::parse(p.to_string()).amplitude, 1.0 / 3.0);
}

TEST(ImagePerturbation, BadSpecsSayWhatIsWrong) {
    const std::string forms = "expected none, even[:MIN-MAX]";
    EXPECT_THAT(error_of("even:2-1"), HasSubstr("'even:2-1'"));
    EXPECT_THAT(error_of("even:2-1"),
                HasSubstr("ImagePerturbation.min_factor = 2: must be <= max_factor = 1"));
    EXPECT_THAT(error_of("foo"), HasSubstr("'foo': unknown kind 'foo'"));
    EXPECT_THAT(error_of("foo"), HasSubstr(forms));
    EXPECT_THAT(error_of("foo"), HasSubstr("gaussian[:SIGMA]"));
    EXPECT_THAT(error_of("salt:1.5"),
                HasSubstr("ImagePerturbation.amplitude = 1.5: the salt fraction"));
    EXPECT_THAT(error_of("salt:1.5"), HasSubstr("(0, 1]"));
    EXPECT_THAT(error_of("gaussian:-1"), HasSubstr("ImagePerturbation.amplitude = -1: Gaussian"));
    EXPECT_THAT(error_of("random:25x"), HasSubstr("'25x' is not a number"));
    EXPECT_THAT(error_of("even:0.5"), HasSubstr("'0.5' is not MIN-MAX"));
    EXPECT_THAT(error_of("even:0.5-"), HasSubstr("is not MIN-MAX"));
    EXPECT_THAT(error_of("even:0.5-11"), HasSubstr("max_factor = 11: must be in [0, 10]"));
    EXPECT_THAT(error_of("random:nan"), HasSubstr("amplitude = nan"));
    EXPECT_THAT(error_of("none:3"), HasSubstr("none takes no value"));
    EXPECT_THAT(error_of(""), HasSubstr("unknown kind ''"));
    EXPECT_THAT(error_of("Gaussian:15"), HasSubstr(forms));
}

TEST(ImagePerturbation, PerturbOneViewTouchesOnlyTheChosenView) {
    gmf::PairViews views;
    views.src_image = textured(20, 10);
    views.tgt_image = textured(16, 12);
    const auto src = views.src_image, tgt = views.tgt_image;
    const auto p = ImagePerturbation::parse("gaussian:15");

    gmf::Rng rng(4), same(4);
    data::perturb_one_view(&views, p, 1, rng);
    EXPECT_EQ(views.src_image.data, src.data);
    EXPECT_EQ(views.tgt_image.data, data::perturb_image(tgt, p, same).data);

    views.tgt_image = tgt;
    data::perturb_one_view(&views, p, 0, rng);
    EXPECT_NE(views.src_image.data, src.data);
    EXPECT_EQ(views.tgt_image.data, tgt.data);

    EXPECT_THROW(data::perturb_one_view(&views, p, 2, rng), gmf::InvalidArgument);
    EXPECT_THROW(data::perturb_one_view(nullptr, p, 0, rng), gmf::InvalidArgument);
    gmf::PairViews none;
    none.tgt_name = "cloud_bin_3.color.png";
    data::perturb_one_view(&none, ImagePerturbation{}, 1, rng);  // none: no images needed
    try {
        data::perturb_one_view(&none, p, 1, rng);
        FAIL() << "empty target accepted";
    } catch (const gmf::InvalidArgument& e) {
        EXPECT_THAT(e.what(), HasSubstr("the target image (cloud_bin_3.color.png) has no pixels"));
    }
}
