// SPDX-License-Identifier: MIT
#include "gmf/io/detail/text.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>
#include <system_error>

#include "gmf/core/error.hpp"

namespace gmf::io::detail {

bool LineCursor::next(std::string_view* line) {
    if (pos_ >= text_.size()) return false;
    // The newline is looked for in the next kMaxLineBytes only (text.hpp).
    const std::size_t window = std::min(text_.size() - pos_, kMaxLineBytes);
    const std::size_t nl = text_.substr(pos_, window).find('\n');
    const std::size_t len = nl == std::string_view::npos ? window : nl;
    std::string_view l = text_.substr(pos_, len);
    if (!l.empty() && l.back() == '\r') l.remove_suffix(1);
    pos_ += nl == std::string_view::npos ? len : len + 1;
    line_ = add_lines(line_, 1);
    *line = l;
    return true;
}

bool LineCursor::next_nonblank(std::string_view* line) {
    while (next(line)) {
        if (!is_blank(*line)) return true;
    }
    return false;
}

bool is_space(char c) {
    return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\v' || c == '\f';
}

bool is_blank(std::string_view s) {
    for (char c : s) {
        if (!is_space(c)) return false;
    }
    return true;
}

std::string_view trim(std::string_view s) {
    while (!s.empty() && is_space(s.front())) s.remove_prefix(1);
    while (!s.empty() && is_space(s.back())) s.remove_suffix(1);
    return s;
}

std::vector<std::string_view> split_fields(std::string_view line, bool commas) {
    std::vector<std::string_view> out;
    std::size_t i = 0;
    const auto sep = [&](char c) { return is_space(c) || (commas && c == ','); };
    while (i < line.size()) {
        while (i < line.size() && sep(line[i])) ++i;
        const std::size_t start = i;
        while (i < line.size() && !sep(line[i])) ++i;
        if (i > start) out.push_back(line.substr(start, i - start));
    }
    return out;
}

namespace {

template <typename T>
bool parse_whole(std::string_view token, T* out) {
    // from_chars takes no '+'; accept one, but not "+-1".
    if (!token.empty() && token.front() == '+') {
        token.remove_prefix(1);
        if (!token.empty() && token.front() == '-') return false;
    }
    if (token.empty()) return false;
    T value{};
    const auto [ptr, ec] = std::from_chars(token.data(), token.data() + token.size(), value);
    if (ec != std::errc() || ptr != token.data() + token.size()) return false;
    *out = value;
    return true;
}

}  // namespace

bool parse_double(std::string_view token, double* out) { return parse_whole(token, out); }
bool parse_float(std::string_view token, float* out) { return parse_whole(token, out); }
bool parse_int64(std::string_view token, std::int64_t* out) { return parse_whole(token, out); }
bool parse_uint64(std::string_view token, std::uint64_t* out) {
    if (!token.empty() && token.front() == '-') return false;
    return parse_whole(token, out);
}

std::string quote(std::string_view token) {
    constexpr std::size_t kMax = 40;
    std::string out = "'";
    for (std::size_t i = 0; i < token.size() && i < kMax; ++i) {
        const unsigned char c = static_cast<unsigned char>(token[i]);
        out += (c >= 0x20 && c < 0x7f) ? static_cast<char>(c) : '?';
    }
    if (token.size() > kMax) out += "...";
    out += "'";
    return out;
}

std::string at(const std::string& name, int line, const std::string& what) {
    if (line <= 0) return name + ": " + what;
    return name + ": line " + std::to_string(line) + ": " + what;
}

void fail(const std::string& name, int line, const std::string& what) {
    throw FormatError(at(name, line, what));
}

void parse_numbers(std::string_view line, const std::string& name, int line_no, double* out, int n,
                   const std::string& what, bool commas) {
    const auto fields = split_fields(line, commas);
    if (fields.size() != static_cast<std::size_t>(n)) {
        fail(name, line_no,
             "expected " + std::to_string(n) + " numbers (" + what + "), got " +
                 std::to_string(fields.size()));
    }
    for (int k = 0; k < n; ++k) {
        double v = 0.0;
        if (!parse_double(fields[k], &v)) {
            fail(name, line_no, "not a number: " + quote(fields[k]) + " (" + what + ")");
        }
        if (!std::isfinite(v)) {
            fail(name, line_no, "non-finite value " + quote(fields[k]) + " (" + what + ")");
        }
        out[k] = v;
    }
}

std::string format_double(double v) {
    char buf[64];
    const auto [ptr, ec] = std::to_chars(buf, buf + sizeof buf, v);
    return ec == std::errc() ? std::string(buf, ptr) : std::string("nan");
}

std::string format_float(float v) {
    char buf[64];
    const auto [ptr, ec] = std::to_chars(buf, buf + sizeof buf, v);
    return ec == std::errc() ? std::string(buf, ptr) : std::string("nan");
}

}  // namespace gmf::io::detail
