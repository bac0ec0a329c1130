// SPDX-License-Identifier: MIT
#include "gmf/evaluation/html_report.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>

#include "gmf/core/error.hpp"
#include "gmf/evaluation/plots.hpp"
#include "gmf/io/atomic_file.hpp"
#include "gmf/io/image.hpp"

namespace gmf::evaluation {

namespace {

const char* const kCss =
    R"(body{font-family:system-ui,-apple-system,"Segoe UI",sans-serif;margin:0;color:#222;background:#fafafa}
header{background:#263238;color:#fff;padding:14px 24px}
header h1{margin:0;font-size:22px}
nav{padding:8px 24px;background:#eceff1;font-size:14px}
nav ul{margin:0;padding:0;list-style:none;display:flex;flex-wrap:wrap;gap:4px 18px}
nav a{color:#1565c0;text-decoration:none}
main{padding:8px 24px 40px;max-width:1400px}
section{margin-top:18px}
h2{font-size:19px;border-bottom:1px solid #cfd8dc;padding-bottom:4px}
h3{font-size:16px}
table{border-collapse:collapse;margin:8px 0 14px;background:#fff;font-size:13px}
caption{caption-side:top;text-align:left;font-weight:bold;padding:4px 0}
th,td{border:1px solid #cfd8dc;padding:4px 8px}
th{background:#eceff1}
td.num,th.num{text-align:right;font-variant-numeric:tabular-nums}
tbody tr:nth-child(even){background:#f5f7f8}
figure{margin:10px 0 18px;display:inline-block;vertical-align:top;margin-right:18px}
figcaption{font-size:13px;color:#555;margin-top:4px;max-width:900px}
figure img{max-width:100%;height:auto;border:1px solid #cfd8dc}
pre{background:#fff;border:1px solid #cfd8dc;padding:8px;overflow:auto;font-size:12px}
.report-problem{background:#b00020;color:#fff;padding:8px 24px;font-weight:bold}
.gmf-viewer{background:#fff;border:1px solid #cfd8dc;margin:10px 0 4px;max-width:1100px}
.gmf-viewer-bar{display:flex;flex-wrap:wrap;gap:6px;padding:6px}
.gmf-viewer button{font:inherit;font-size:13px;padding:3px 10px;border:1px solid #90a4ae;background:#eceff1;border-radius:3px;cursor:pointer}
.gmf-viewer button[aria-pressed=true]{background:#263238;color:#fff}
.gmf-viewer canvas{display:block;touch-action:none;cursor:grab}
.gmf-viewer-status{font-size:13px;color:#333;margin:4px 8px 8px}
p.caption{font-size:13px;color:#555;margin-top:0}
)";

std::string trim(const std::string& s) {
    const auto b = s.find_first_not_of(" \t\r\n");
    if (b == std::string::npos) return {};
    return s.substr(b, s.find_last_not_of(" \t\r\n") - b + 1);
}

std::vector<std::string> split_row(const std::string& line, std::size_t lineno) {
    const std::string t = trim(line);
    if (t.size() < 2 || t.front() != '|' || t.back() != '|') {
        throw FormatError("parse_markdown_table: line " + std::to_string(lineno) +
                          ": a table row starts and ends with '|': '" + t + "'");
    }
    std::vector<std::string> cells;
    std::size_t start = 1;
    for (std::size_t k = 1; k < t.size(); ++k) {
        if (t[k] == '|') {
            cells.push_back(trim(t.substr(start, k - start)));
            start = k + 1;
        }
    }
    return cells;
}

bool is_alignment(const std::string& cell) {
    const std::string c = trim(cell);
    const std::size_t b = c.size() && c.front() == ':', e = c.size() && c.back() == ':';
    if (c.size() < b + e + 1) return false;
    return std::all_of(c.begin() + long(b), c.end() - long(e), [](char ch) { return ch == '-'; });
}

std::string lower(std::string s) {
    std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
    return s;
}

const char kAlphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

}  // namespace

std::string base64_encode(std::string_view in) {
    std::string out;
    out.reserve((in.size() + 2) / 3 * 4);
    for (std::size_t k = 0; k < in.size(); k += 3) {
        const std::size_t n = std::min<std::size_t>(3, in.size() - k);
        std::uint32_t v = 0;
        for (std::size_t j = 0; j < 3; ++j) {
            v = (v << 8) | (j < n ? static_cast<unsigned char>(in[k + j]) : 0u);
        }
        for (std::size_t j = 0; j < 4; ++j) {
            out += j <= n ? kAlphabet[(v >> (18 - 6 * j)) & 63] : '=';
        }
    }
    return out;
}

std::string base64_decode(std::string_view in) {
    if (in.size() % 4 != 0) {
        throw FormatError("base64_decode: length " + std::to_string(in.size()) +
                          " is not a multiple of 4");
    }
    std::string out;
    out.reserve(in.size() / 4 * 3);
    for (std::size_t k = 0; k < in.size(); k += 4) {
        std::uint32_t v = 0;
        int pad = 0;
        for (std::size_t j = 0; j < 4; ++j) {
            const char c = in[k + j];
            int d;
            if (c == '=' && k + 4 == in.size() && j >= 2) {
                ++pad;
                d = 0;
            } else {
                const char* p = pad ? nullptr : std::strchr(kAlphabet, c);
                if (!p || c == '\0') {
                    throw FormatError("base64_decode: bad character at offset " +
                                      std::to_string(k + j));
                }
                d = int(p - kAlphabet);
            }
            v = (v << 6) | std::uint32_t(d);
        }
        for (int j = 0; j < 3 - pad; ++j) out += char((v >> (16 - 8 * j)) & 255);
    }
    return out;
}

Table parse_markdown_table(const std::string& md) {
    Table t;
    std::size_t lineno = 0, start = 0;
    int row = 0;
    while (start <= md.size()) {
        std::size_t end = md.find('\n', start);
        if (end == std::string::npos) end = md.size();
        const std::string line = md.substr(start, end - start);
        start = end + 1;
        ++lineno;
        if (trim(line).empty()) continue;
        std::vector<std::string> cells = split_row(line, lineno);
        if (row == 0) {
            t.header = std::move(cells);
        } else if (row == 1) {
            if (cells.size() != t.header.size() ||
                !std::all_of(cells.begin(), cells.end(), is_alignment)) {
                throw FormatError("parse_markdown_table: line " + std::to_string(lineno) +
                                  ": expected an alignment row of " +
                                  std::to_string(t.header.size()) + " cells like |---|---:|");
            }
            for (const auto& c : cells)
                t.right_align.push_back(c.back() == ':' && c.front() != ':');
        } else {
            if (cells.size() != t.header.size()) {
                throw FormatError("parse_markdown_table: line " + std::to_string(lineno) + ": " +
                                  std::to_string(cells.size()) + " cells, the header has " +
                                  std::to_string(t.header.size()));
            }
            t.rows.push_back(std::move(cells));
        }
        ++row;
    }
    if (row < 2) throw FormatError("parse_markdown_table: no header and alignment row");
    return t;
}

Table summary_table(const std::vector<ReportRow>& rows) {
    return parse_markdown_table(markdown_table(rows));
}

Table delta_table(const std::vector<SummaryDelta>& deltas, int decimals) {
    Table t;
    t.header.push_back("method");
    t.right_align.push_back(false);
    if (!deltas.empty()) {
        for (const auto& f : deltas.front().fields) {
            for (const std::string& h : {f + " W", f + " Wo", "\xCE\x94" + f}) {
                t.header.push_back(h);
                t.right_align.push_back(true);
            }
        }
    }
    const auto num = [&](double v, bool sign) {
        if (!std::isfinite(v)) return std::string("-");
        return (sign && v > 0 ? "+" : "") + fixed(v, decimals);
    };
    for (const auto& d : deltas) {
        if (d.fields != deltas.front().fields) {
            throw InvalidArgument("delta_table: method '" + d.method + "' has other fields than '" +
                                  deltas.front().method + "'");
        }
        std::vector<std::string> row = {d.method};
        for (std::size_t k = 0; k < d.fields.size(); ++k) {
            row.push_back(num(d.with_images.at(k), false));
            row.push_back(num(d.without_images.at(k), false));
            row.push_back(num(d.delta.at(k), true));
        }
        t.rows.push_back(std::move(row));
    }
    return t;
}

HtmlReport::HtmlReport(std::string title) : title_(std::move(title)) {}

void HtmlReport::section(const std::string& heading, int level) {
    if (level != 2 && level != 3) {
        throw InvalidArgument("HtmlReport::section: level = " + std::to_string(level) +
                              ": must be 2 or 3");
    }
    const int keep = level == 2 ? 0 : std::min(open_sections_, 1);
    for (; open_sections_ > keep; --open_sections_) body_ += "</section>\n";
    const std::string id = "s" + std::to_string(toc_.size() + 1) + "-" +
                           std::to_string(body_.size());  // unique and deterministic
    body_ += "<section id=\"" + id + "\">\n<h" + std::to_string(level) + ">" + escape_xml(heading) +
             "</h" + std::to_string(level) + ">\n";
    ++open_sections_;
    if (level == 2) toc_.emplace_back(id, heading);
}

void HtmlReport::paragraph(const std::string& text) {
    body_ += "<p>" + escape_xml(text) + "</p>\n";
}

void HtmlReport::preformatted(const std::string& text) {
    body_ += "<pre>" + escape_xml(text) + "</pre>\n";
}

void HtmlReport::table(const Table& t, const std::string& caption) {
    const auto cls = [&](std::size_t c) {
        return c < t.right_align.size() && t.right_align[c] ? " class=\"num\"" : "";
    };
    std::string h = "<table>\n";
    if (!caption.empty()) h += "<caption>" + escape_xml(caption) + "</caption>\n";
    h += "<thead><tr>";
    for (std::size_t c = 0; c < t.header.size(); ++c) {
        h += std::string("<th") + cls(c) + ">" + escape_xml(t.header[c]) + "</th>";
    }
    h += "</tr></thead>\n<tbody>\n";
    for (const auto& row : t.rows) {
        if (row.size() != t.header.size()) {
            throw InvalidArgument("HtmlReport::table: a row has " + std::to_string(row.size()) +
                                  " cells, the header " + std::to_string(t.header.size()));
        }
        h += "<tr>";
        for (std::size_t c = 0; c < row.size(); ++c) {
            h += std::string("<td") + cls(c) + ">" + escape_xml(row[c]) + "</td>";
        }
        h += "</tr>\n";
    }
    body_ += h + "</tbody>\n</table>\n";
}

void HtmlReport::svg(const std::string& svg_text, const std::string& caption) {
    std::string s = trim(svg_text);
    const std::string ns = " xmlns=\"http://www.w3.org/2000/svg\"";
    for (auto p = s.find(ns); p != std::string::npos; p = s.find(ns)) s.erase(p, ns.size());
    const std::string l = lower(s);
    if (l.rfind("<svg", 0) != 0 || l.size() < 10 || l.compare(l.size() - 6, 6, "</svg>") != 0) {
        throw InvalidArgument("HtmlReport::svg: not one <svg>...</svg> element");
    }
    for (const char* bad : {"://", "href", "src=", "<script", "<foreignobject", "@import"}) {
        if (l.find(bad) != std::string::npos) {
            throw InvalidArgument(std::string("HtmlReport::svg: holds '") + bad +
                                  "', a report must have no external reference");
        }
    }
    for (auto p = l.find("url("); p != std::string::npos; p = l.find("url(", p + 4)) {
        if (l.compare(p + 4, 1, "#") != 0) {
            throw InvalidArgument("HtmlReport::svg: url() to something other than an #id");
        }
    }
    body_ += "<figure>\n" + s + "\n";
    if (!caption.empty()) body_ += "<figcaption>" + escape_xml(caption) + "</figcaption>\n";
    body_ += "</figure>\n";
}

void HtmlReport::png(std::string_view bytes, const std::string& alt, const std::string& caption,
                     int width_px) {
    static const char kSig[] = "\x89PNG\r\n\x1a\n";
    if (bytes.size() < 8 || bytes.substr(0, 8) != std::string_view(kSig, 8)) {
        throw InvalidArgument("HtmlReport::png: '" + alt + "' is not PNG data (" +
                              std::to_string(bytes.size()) + " bytes, no PNG signature)");
    }
    body_ += "<figure>\n<img alt=\"" + escape_xml(alt) + "\"" +
             (width_px > 0 ? " width=\"" + std::to_string(width_px) + "\"" : "") +
             " src=\"data:image/png;base64," + base64_encode(bytes) + "\">\n";
    if (!caption.empty()) body_ += "<figcaption>" + escape_xml(caption) + "</figcaption>\n";
    body_ += "</figure>\n";
}

void HtmlReport::image(const ColorImage& image, const std::string& alt, const std::string& caption,
                       int width_px) {
    png(io::encode_png(image, alt), alt, caption, width_px);
}

void HtmlReport::viewer(const PointCloud& source, const PointCloud& target,
                        const std::vector<ViewerPose>& poses, const std::string& caption,
                        const PointViewerOptions& options) {
    body_ += point_viewer_html(source, target, poses, "viewer-" + std::to_string(++viewers_),
                               options);
    if (!caption.empty()) body_ += "<p class=\"caption\">" + escape_xml(caption) + "</p>\n";
}

std::string HtmlReport::html() const {
    std::string h =
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
        "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n<title>" +
        escape_xml(title_) + "</title>\n<style>\n" + kCss + "</style>\n<script>\n" +
        report_check_script() + "</script>\n</head>\n<body>\n<header><h1>" + escape_xml(title_) + "</h1></header>\n";
    if (!toc_.empty()) {
        h += "<nav><ul>\n";
        for (const auto& [id, heading] : toc_) {
            h += "<li><a href=\"#" + id + "\">" + escape_xml(heading) + "</a></li>\n";
        }
        h += "</ul></nav>\n";
    }
    h += "<main>\n" + body_;
    for (int k = 0; k < open_sections_; ++k) h += "</section>\n";
    h += "</main>\n";
    if (viewers_ > 0) h += "<script>\n" + point_viewer_script() + "</script>\n";
    return h + "</body>\n</html>\n";
}

void HtmlReport::write(const std::filesystem::path& path) const {
    io::write_file_atomic(path, html());
}

}  // namespace gmf::evaluation
