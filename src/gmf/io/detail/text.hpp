// SPDX-License-Identifier: MIT
// Shared pieces of the text readers: line splitting with line numbers (CRLF tolerated), strict
// locale-independent number parsing, and error messages of the form "name: line 7: problem".
#pragma once

#include <climits>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace gmf::io::detail {

// No text format gmf reads has lines this long. LineCursor returns a longer line in pieces of this
// size, so that the parser fails on the first piece instead of scanning a large binary file (or a
// 40 GB sparse one) for a newline.
inline constexpr std::size_t kMaxLineBytes = std::size_t{1} << 20;

// Iterates over the lines of a text, numbered from 1, without their "\n" or "\r\n"; a line over
// kMaxLineBytes comes back as pieces of that size, each counted as a line.
class LineCursor {
   public:
    explicit LineCursor(std::string_view text) : text_(text) {}

    // The next line (false at the end of the text).
    bool next(std::string_view* line);
    // The next line that has a non-blank character.
    bool next_nonblank(std::string_view* line);
    // The number of the line last returned (0 before the first).
    int line_number() const { return line_; }
    // The byte offset just past the line last returned, its newline included.
    std::size_t offset() const { return pos_; }

   private:
    std::string_view text_;
    std::size_t pos_ = 0;
    int line_ = 0;
};

// a + b for non-negative line numbers, saturating at INT_MAX: a file of 2^31 newlines is 2 GB,
// but signed overflow is undefined whatever the size.
inline int add_lines(int a, int b) { return b > INT_MAX - a ? INT_MAX : a + b; }

bool is_space(char c);
bool is_blank(std::string_view s);
std::string_view trim(std::string_view s);

// Splits on runs of blanks (space, tab, CR, VT, FF), and on commas too when `commas` is set.
std::vector<std::string_view> split_fields(std::string_view line, bool commas = false);

// Parse the whole token or fail. A leading '+' is accepted. parse_double also accepts "nan" and
// "inf" (callers reject them with a message that says so); out-of-range values fail.
bool parse_double(std::string_view token, double* out);
bool parse_float(std::string_view token, float* out);
bool parse_int64(std::string_view token, std::int64_t* out);
bool parse_uint64(std::string_view token, std::uint64_t* out);

// The token for an error message: quoted, at most 40 characters, non-printables as '?'.
std::string quote(std::string_view token);

// "name: line N: what" (line <= 0 leaves the line out).
std::string at(const std::string& name, int line, const std::string& what);
[[noreturn]] void fail(const std::string& name, int line, const std::string& what);

// Parses exactly `n` finite numbers from `line` into out[0..n), or throws FormatError naming
// `what` (e.g. "row 2 of the pose"), the expected and the found count, or the bad token.
void parse_numbers(std::string_view line, const std::string& name, int line_no, double* out, int n,
                   const std::string& what, bool commas = false);

// Shortest text that reads back to the same value (std::to_chars round trip).
std::string format_double(double v);
std::string format_float(float v);

}  // namespace gmf::io::detail
