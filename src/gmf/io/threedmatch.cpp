// SPDX-License-Identifier: MIT
#include "gmf/io/threedmatch.hpp"

#include <climits>
#include <cmath>

#include "gmf/core/error.hpp"
#include "gmf/io/mapped_file.hpp"
#include "gmf/io/atomic_file.hpp"
#include "gmf/io/detail/text.hpp"

namespace gmf::io {

namespace {

int parse_index(std::string_view tok, const std::string& name, int ln, const char* what) {
    std::int64_t v = 0;
    if (!detail::parse_int64(tok, &v) || v < 0 || v > INT_MAX) {
        detail::fail(
            name, ln,
            std::string(what) + ": expected a non-negative integer, got " + detail::quote(tok));
    }
    return static_cast<int>(v);
}

// Reads "i j n" headers each followed by a rows x rows matrix.
template <typename Entry, int N, typename Set>
std::vector<Entry> parse_blocks(std::string_view text, const std::string& name, const char* kind,
                                Set set_row) {
    std::vector<Entry> out;
    detail::LineCursor cur(text);
    std::string_view line;
    while (cur.next_nonblank(&line)) {
        const int ln = cur.line_number();
        const auto f = detail::split_fields(line);
        if (f.size() != 3) {
            detail::fail(name, ln,
                         std::string("expected a block header 'i j n' (3 integers), got ") +
                             std::to_string(f.size()) + " values");
        }
        Entry e;
        e.i = parse_index(f[0], name, ln, "i");
        e.j = parse_index(f[1], name, ln, "j");
        e.n = parse_index(f[2], name, ln, "n");
        const std::string pair = "(" + std::to_string(e.i) + ", " + std::to_string(e.j) + ")";
        for (int r = 0; r < N; ++r) {
            if (!cur.next_nonblank(&line)) {
                detail::fail(name, cur.line_number(),
                             std::string("file ends inside the ") + kind + " of pair " + pair +
                                 ": " + std::to_string(r) + " of " + std::to_string(N) + " rows");
            }
            double v[N];
            detail::parse_numbers(line, name, cur.line_number(), v, N,
                                  std::string("row ") + std::to_string(r + 1) + " of the " + kind +
                                      " of pair " + pair);
            set_row(&e, r, v);
        }
        out.push_back(e);
    }
    return out;
}

template <typename Matrix>
std::string format_matrix(const Matrix& m, const std::string& name, const std::string& pair) {
    if (!m.allFinite()) {
        throw InvalidArgument(name + ": cannot write: the matrix of pair " + pair +
                              " is not finite");
    }
    std::string out;
    for (int r = 0; r < m.rows(); ++r) {
        for (int c = 0; c < m.cols(); ++c) {
            out += (c == 0 ? "" : "\t ") + detail::format_double(m(r, c));
        }
        out += '\n';
    }
    return out;
}

std::string pair_name(int i, int j);

std::string header(int i, int j, int n, const std::string& name) {
    if (i < 0 || j < 0 || n < 0) {
        throw InvalidArgument(name + ": cannot write: pair " + pair_name(i, j) + " with n " +
                              std::to_string(n) + " has a negative index");
    }
    return std::to_string(i) + "\t " + std::to_string(j) + "\t " + std::to_string(n) + "\n";
}

std::string pair_name(int i, int j) {
    return "(" + std::to_string(i) + ", " + std::to_string(j) + ")";
}

}  // namespace

std::vector<GtLogEntry> parse_gt_log(std::string_view text, const std::string& name) {
    return parse_blocks<GtLogEntry, 4>(text, name, "4x4 matrix",
                                       [](GtLogEntry* e, int r, const double* v) {
                                           for (int c = 0; c < 4; ++c) e->T(r, c) = v[c];
                                       });
}

std::vector<GtInfoEntry> parse_gt_info(std::string_view text, const std::string& name) {
    return parse_blocks<GtInfoEntry, 6>(text, name, "6x6 information matrix",
                                        [](GtInfoEntry* e, int r, const double* v) {
                                            for (int c = 0; c < 6; ++c) e->info(r, c) = v[c];
                                        });
}

std::vector<OverlapEntry> parse_gt_overlap(std::string_view text, const std::string& name) {
    std::vector<OverlapEntry> out;
    detail::LineCursor cur(text);
    std::string_view line;
    while (cur.next_nonblank(&line)) {
        const int ln = cur.line_number();
        const auto f = detail::split_fields(line, /*commas=*/true);
        if (f.size() != 3) {
            detail::fail(name, ln,
                         "expected 'i,j,overlap', got " + std::to_string(f.size()) + " values");
        }
        OverlapEntry e;
        e.i = parse_index(f[0], name, ln, "i");
        e.j = parse_index(f[1], name, ln, "j");
        if (!detail::parse_double(f[2], &e.overlap) || !(e.overlap >= 0.0 && e.overlap <= 1.0)) {
            detail::fail(name, ln,
                         "overlap must be a number in [0, 1], got " + detail::quote(f[2]));
        }
        out.push_back(e);
    }
    return out;
}

std::vector<GtLogEntry> read_gt_log(const std::filesystem::path& path) {
    return parse_gt_log(MappedFile(path).bytes(), path.string());
}
std::vector<GtInfoEntry> read_gt_info(const std::filesystem::path& path) {
    return parse_gt_info(MappedFile(path).bytes(), path.string());
}
std::vector<OverlapEntry> read_gt_overlap(const std::filesystem::path& path) {
    return parse_gt_overlap(MappedFile(path).bytes(), path.string());
}

void write_gt_log(const std::filesystem::path& path, const std::vector<GtLogEntry>& entries) {
    std::string out;
    for (const GtLogEntry& e : entries) {
        out += header(e.i, e.j, e.n, path.string()) +
               format_matrix(e.T, path.string(), pair_name(e.i, e.j));
    }
    write_file_atomic(path, out);
}

void write_gt_info(const std::filesystem::path& path, const std::vector<GtInfoEntry>& entries) {
    std::string out;
    for (const GtInfoEntry& e : entries) {
        out += header(e.i, e.j, e.n, path.string()) +
               format_matrix(e.info, path.string(), pair_name(e.i, e.j));
    }
    write_file_atomic(path, out);
}

void write_gt_overlap(const std::filesystem::path& path, const std::vector<OverlapEntry>& entries) {
    std::string out;
    for (const OverlapEntry& e : entries) {
        header(e.i, e.j, 0, path.string());
        if (!(e.overlap >= 0.0 && e.overlap <= 1.0)) {
            throw InvalidArgument(path.string() + ": cannot write: overlap of pair " +
                                  pair_name(e.i, e.j) + " is " + detail::format_double(e.overlap) +
                                  ", not in [0, 1]");
        }
        out += std::to_string(e.i) + "," + std::to_string(e.j) + "," +
               detail::format_double(e.overlap) + "\n";
    }
    write_file_atomic(path, out);
}

}  // namespace gmf::io
