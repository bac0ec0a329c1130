// SPDX-License-Identifier: MIT
#include "gmf/correspondence/correspondence_txt.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <string>

#include "gmf/core/error.hpp"

namespace gmf::correspondence {

Correspondences read_correspondences_txt(const std::string& path) {
    std::ifstream in(path);
    if (!in) throw IoError(path + ": cannot open for reading");
    Correspondences c;
    std::string line;
    std::size_t line_no = 0;
    while (std::getline(in, line)) {
        ++line_no;
        const char* s = line.c_str();
        while (*s == ' ' || *s == '\t' || *s == '\r') ++s;
        if (*s == '\0' || *s == '#') continue;
        double v[6];
        int count = 0;
        while (true) {
            while (*s == ' ' || *s == '\t' || *s == '\r' || *s == ',') ++s;
            if (*s == '\0') break;
            char* end = nullptr;
            errno = 0;
            const double x = std::strtod(s, &end);
            if (end == s || errno == ERANGE) {
                throw FormatError(path + ": line " + std::to_string(line_no) +
                                  ": expected a number at \"" + std::string(s).substr(0, 20) +
                                  "\"");
            }
            if (!std::isfinite(x)) {
                throw FormatError(path + ": line " + std::to_string(line_no) +
                                  ": non-finite coordinate");
            }
            if (count == 6) {
                throw FormatError(path + ": line " + std::to_string(line_no) +
                                  ": more than 6 numbers (expected xs ys zs xt yt zt)");
            }
            v[count++] = x;
            s = end;
        }
        if (count != 6) {
            throw FormatError(path + ": line " + std::to_string(line_no) + ": " +
                              std::to_string(count) + " numbers (expected xs ys zs xt yt zt)");
        }
        c.src.emplace_back(v[0], v[1], v[2]);
        c.tgt.emplace_back(v[3], v[4], v[5]);
    }
    if (in.bad()) throw IoError(path + ": read error after line " + std::to_string(line_no));
    return c;
}

}  // namespace gmf::correspondence
