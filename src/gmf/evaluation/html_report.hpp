// SPDX-License-Identifier: MIT
// A self-contained HTML report: one file with inline CSS, inline SVG charts, PNG images as
// base64 data: URIs and its own scripts (a self-check, the 3-D viewer), and no external reference
// at all, so it opens offline, can be mailed or archived with a run, and never fetches anything.
// The self-check (report_check.js) puts a banner on a report whose images or views fail and leaves
// its findings on <html data-report-check>, which the browser tests read. Text is always escaped; "://" in text is written
// as an entity, so the file never holds a literal "http://" either.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "gmf/core/image.hpp"
#include "gmf/evaluation/curves.hpp"
#include "gmf/evaluation/point_viewer.hpp"
#include "gmf/evaluation/report.hpp"

namespace gmf::evaluation {

// A plain table of strings; right_align[c] for numeric columns (missing entries = left).
struct Table {
    std::vector<std::string> header;
    std::vector<std::vector<std::string>> rows;
    std::vector<bool> right_align;
};

// The pipe table of markdown_table() and similar: header row, alignment row ("---:" = right),
// body rows. FormatError naming the line when it is not such a table or a row has another width.
Table parse_markdown_table(const std::string& markdown);

// The report.hpp columns for `rows` (parsed from markdown_table, so both stay identical).
Table summary_table(const std::vector<ReportRow>& rows);

// method | field W | field Wo | Δ field ... with `decimals` digits; NaN prints "-".
Table delta_table(const std::vector<SummaryDelta>& deltas, int decimals = 2);

class HtmlReport {
   public:
    explicit HtmlReport(std::string title);

    // Starts a new <section> with an <h2> (level 2) or an <h3> sub-heading (level 3) inside the
    // current section. Headings of level 2 are listed in the table of contents.
    void section(const std::string& heading, int level = 2);
    void paragraph(const std::string& text);
    void preformatted(const std::string& text);  // e.g. a JSON excerpt or a command line
    void table(const Table& table, const std::string& caption = {});
    // InvalidArgument when `svg` is not one <svg> element, or holds a reference (href, src=,
    // url( other than #ids, "://"); the standard xmlns declaration is dropped, HTML5 needs none.
    void svg(const std::string& svg, const std::string& caption = {});
    // PNG bytes (checked by signature) as a data: URI <img>; width_px > 0 scales the display.
    void png(std::string_view png_bytes, const std::string& alt, const std::string& caption = {},
             int width_px = 0);
    void image(const ColorImage& image, const std::string& alt, const std::string& caption = {},
               int width_px = 0);

    // The interactive 3-D view of a pair (point_viewer.hpp); the viewer's script is added once.
    void viewer(const PointCloud& source, const PointCloud& target,
                const std::vector<ViewerPose>& poses, const std::string& caption = {},
                const PointViewerOptions& options = {});

    std::string html() const;
    void write(const std::filesystem::path& path) const;  // atomic

   private:
    std::string title_;
    std::string body_;
    std::vector<std::pair<std::string, std::string>> toc_;  // id, heading
    int open_sections_ = 0;  // 0, 1 (h2 section) or 2 (h3 inside it)
    int viewers_ = 0;
};

std::string base64_encode(std::string_view bytes);
// FormatError for characters outside the alphabet or a bad length/padding.
std::string base64_decode(std::string_view text);

}  // namespace gmf::evaluation
