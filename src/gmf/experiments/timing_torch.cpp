// SPDX-License-Identifier: MIT
#include "gmf/experiments/timing.hpp"

#include <algorithm>
#include <thread>

#include "gmf/core/error.hpp"
#include "gmf/core/rng.hpp"
#include "gmf/experiments/experiment_sets.hpp"
#include "gmf/io/atomic_file.hpp"
#include "gmf/io/image.hpp"
#include "gmf/models/gmf/image_preprocessing.hpp"

namespace gmf::experiments {

namespace fs = std::filesystem;

TimingStudy timing_study(const ExperimentOptions& o) {
    o.validate();
    const auto sets = experiment_sets(o);
    const auto first = first_pair_with_images(o, sets.front());
    if (!first) {
        throw IoError(sets.front().root.string() + ": no pair with two images to time GMF on");
    }
    const data::FragmentPair& p = first->pair;
    const Correspondences& c = first->correspondences;
    models::ImagePreprocessing ip;  // the reference's 160×120
    const torch::Tensor src_image =
        models::image_tensor(io::read_color_image(p.src_image), ip).unsqueeze(0);
    const torch::Tensor tgt_image =
        models::image_tensor(io::read_color_image(p.tgt_image), ip).unsqueeze(0);
    experiments::GMFTimingOptions to;
    to.sizes = o.timing_sizes;
    to.repetitions = o.timing_repetitions;
    to.threads = o.threads > 0 ? o.threads : int(std::max(1u, std::thread::hardware_concurrency()));
    TimingStudy s;
    s.data = o.data.string();
    s.sizes = o.timing_sizes;
    s.timing = experiments::time_gmf_components(
        [&](int64_t n) {
            // Evenly spread over the pair's set when it is large enough, else drawn with
            // replacement: every N times the same pair's geometry.
            Rng rng(o.seed ^ static_cast<std::uint64_t>(n));
            Correspondences sub;
            for (int64_t k = 0; k < n; ++k) {
                const std::size_t i =
                    static_cast<std::size_t>(n) <= c.size()
                        ? static_cast<std::size_t>(k) * c.size() / static_cast<std::size_t>(n)
                        : static_cast<std::size_t>(rng.uniform() * static_cast<double>(c.size())) %
                              c.size();
                sub.src.push_back(c.src[i]);
                sub.tgt.push_back(c.tgt[i]);
            }
            models::BackboneInput in = models::BackboneInput::from_correspondences(sub);
            in.src_image = src_image;
            in.tgt_image = tgt_image;
            return in;
        },
        to);
    s.pair = p.scene + " (" + std::to_string(p.i) + ", " + std::to_string(p.j) + "), " +
             std::to_string(c.size()) + " FPFH correspondences, views " + std::to_string(ip.width) +
             "×" + std::to_string(ip.height) + ", " + std::to_string(to.threads) +
             " threads, median of " + std::to_string(o.timing_repetitions) + " runs";
    s.intro = "Wall time of each GMF component and of the whole PointDSC forward with and without "
              "GMF (paper Table 1), on " + s.pair + ".";
    return s;
}

std::string timing_markdown(const TimingStudy& s) {
    return "# timing\n\n" + s.intro + "\n\n" + experiments::gmf_timing_markdown(s.timing);
}

nlohmann::json timing_json(const TimingStudy& s) {
    nlohmann::json j = {{"experiment", "timing"},
                        {"data", s.data},
                        {"pair", s.pair},
                        {"rows", nlohmann::json::array()},
                        {"overhead_percent", s.timing.overhead_percent}};
    for (const auto& r : s.timing.rows) {
        j["rows"].push_back({{"component", r.component}, {"n", r.n}, {"ms", r.ms}, {"share", r.share}});
    }
    return j;
}

evaluation::HtmlReport timing_html(const TimingStudy& s) {
    evaluation::HtmlReport html("gmf experiment timing");
    html.section("Timing");
    html.paragraph(s.intro);
    html.table(evaluation::parse_markdown_table(experiments::gmf_timing_markdown(s.timing)));
    evaluation::BarChart chart;
    for (int64_t n : s.sizes) chart.series.push_back("N = " + std::to_string(n));
    for (const auto& r : s.timing.rows) {
        if (r.n == s.sizes.front()) chart.groups.push_back(r.component);
    }
    chart.values.assign(chart.series.size(), std::vector<double>(chart.groups.size(), 0.0));
    for (const auto& r : s.timing.rows) {
        const auto si = std::find(s.sizes.begin(), s.sizes.end(), r.n) - s.sizes.begin();
        const auto g = std::find(chart.groups.begin(), chart.groups.end(), r.component) -
                       chart.groups.begin();
        if (static_cast<std::size_t>(g) < chart.groups.size()) chart.values[si][g] = r.ms;
    }
    evaluation::ChartOptions co;
    co.title = "wall ms per component";
    co.y_label = "ms";
    co.width = 900;
    html.svg(evaluation::bar_chart_svg(chart, co));
    return html;
}

void write_timing(const TimingStudy& s, const fs::path& out) {
    fs::create_directories(out);
    io::write_file_atomic(out / "timing.md", timing_markdown(s));
    io::write_file_atomic(out / "timing.json", timing_json(s).dump(2) + "\n");
    timing_html(s).write(out / "timing.html");
}

}  // namespace gmf::experiments
