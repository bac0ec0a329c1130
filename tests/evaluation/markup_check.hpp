// SPDX-License-Identifier: MIT
// A strict-enough well-formedness check for the SVG and HTML the report code emits: every tag is
// closed in order (HTML void elements and "/>" excepted), every '&' starts an entity, and no '<' or
// '>' stands loose in text. A <script> element's text is raw (JavaScript, JSON) and skipped up to
// its "</script>". Not a parser: it knows only the markup we write.
#pragma once

#include <cctype>
#include <set>
#include <string>
#include <vector>

namespace gmf::test {

// Empty when well-formed, else what is wrong and where.
inline std::string markup_problem(const std::string& s) {
    static const std::set<std::string> kVoid = {"meta", "img", "br", "hr", "link", "input"};
    std::vector<std::string> open;
    for (std::size_t k = 0; k < s.size(); ++k) {
        const char c = s[k];
        if (c == '&') {
            std::size_t e = k + 1;
            while (e < s.size() && (std::isalnum(static_cast<unsigned char>(s[e])) || s[e] == '#'))
                ++e;
            if (e == k + 1 || e >= s.size() || s[e] != ';')
                return "bare '&' at " + std::to_string(k);
            continue;
        }
        if (c == '>') return "loose '>' at " + std::to_string(k);
        if (c != '<') continue;
        if (s.compare(k, 9, "<!DOCTYPE") == 0) {
            k = s.find('>', k);
            if (k == std::string::npos) return "unterminated doctype";
            continue;
        }
        const std::size_t end = s.find('>', k);
        if (end == std::string::npos) return "unterminated tag at " + std::to_string(k);
        std::string tag = s.substr(k + 1, end - k - 1);
        for (char q : tag) {
            if (q == '<') return "'<' inside a tag at " + std::to_string(k);
        }
        k = end;
        if (!tag.empty() && tag[0] == '/') {
            const std::string name = tag.substr(1);
            if (open.empty() || open.back() != name) {
                return "</" + name + "> closes <" +
                       (open.empty() ? std::string("nothing") : open.back()) + "> at " +
                       std::to_string(end);
            }
            open.pop_back();
            continue;
        }
        const bool self_closing = !tag.empty() && tag.back() == '/';
        std::size_t n = 0;
        while (n < tag.size() &&
               (std::isalnum(static_cast<unsigned char>(tag[n])) || tag[n] == '-'))
            ++n;
        const std::string name = tag.substr(0, n);
        if (name.empty()) return "empty tag name at " + std::to_string(end);
        // Attribute values are quoted and hold no quote themselves (escaped).
        std::size_t quotes = 0;
        for (char q : tag) quotes += q == '"';
        if (quotes % 2) return "odd quotes in <" + name + "> at " + std::to_string(end);
        if (self_closing || kVoid.count(name)) continue;
        if (name == "script") {
            const std::size_t close = s.find("</script>", k);
            if (close == std::string::npos) return "<script> never closed";
            k = close + 8;
            continue;
        }
        open.push_back(name);
    }
    if (!open.empty()) return "<" + open.back() + "> never closed";
    return {};
}

// How often `needle` occurs in `hay`.
inline std::size_t count_of(const std::string& hay, const std::string& needle) {
    std::size_t n = 0;
    for (auto p = hay.find(needle); p != std::string::npos; p = hay.find(needle, p + 1)) ++n;
    return n;
}

}  // namespace gmf::test
