// SPDX-License-Identifier: MIT
#include "gmf/core/progress.hpp"

#include <unistd.h>

#include <cstdio>

namespace gmf {

namespace {
std::string format_seconds(double s) {
    if (!(s >= 0) || s > 1e7) return "--:--";
    const long total = static_cast<long>(s + 0.5);
    char buf[32];
    if (total >= 3600) {
        std::snprintf(buf, sizeof buf, "%ld:%02ld:%02ld", total / 3600, (total / 60) % 60,
                      total % 60);
    } else {
        std::snprintf(buf, sizeof buf, "%02ld:%02ld", total / 60, total % 60);
    }
    return buf;
}
}  // namespace

Progress::Progress(std::string label, std::size_t total, bool enabled)
    : label_(std::move(label)),
      total_(total),
      enabled_(enabled),
      tty_(isatty(STDERR_FILENO) != 0),
      start_(std::chrono::steady_clock::now()),
      last_draw_(start_) {}

Progress::~Progress() { finish(); }

void Progress::tick(std::size_t n, const std::string& note) {
    done_ += n;
    if (!note.empty()) note_ = note;
    if (!enabled_) return;
    const auto now = std::chrono::steady_clock::now();
    // A terminal redraws at most 10 times a second; a log gets a line every 10 s (or 10% of the work)
    // so CI logs stay short but still show life.
    const double since = std::chrono::duration<double>(now - last_draw_).count();
    const bool step_mark = total_ >= 10 && done_ % (total_ / 10) == 0;
    if ((tty_ && since > 0.1) || (!tty_ && (since > 10.0 || step_mark)) || done_ >= total_) {
        last_draw_ = now;
        draw(false);
    }
}

void Progress::finish() {
    if (finished_) return;
    finished_ = true;
    if (enabled_) draw(true);
}

void Progress::draw(bool final_line) {
    const double elapsed =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    const double rate = elapsed > 0 ? done_ / elapsed : 0.0;
    const double eta = rate > 0 && total_ > done_ ? (total_ - done_) / rate : 0.0;
    const double frac = total_ ? std::min(1.0, double(done_) / double(total_)) : 1.0;
    char stats[160];
    std::snprintf(stats, sizeof stats, "%zu/%zu [%s<%s, %.2f it/s]", done_, total_,
                  format_seconds(elapsed).c_str(), format_seconds(eta).c_str(), rate);
    if (tty_) {
        constexpr int kWidth = 28;
        const int filled = static_cast<int>(frac * kWidth);
        std::string bar(filled, '#');
        bar.resize(kWidth, '.');
        std::fprintf(stderr, "\r%s %3d%% |%s| %s %s\033[K", label_.c_str(), int(frac * 100),
                     bar.c_str(), stats, note_.c_str());
        if (final_line) std::fputc('\n', stderr);
    } else {
        // A log already has the line that reached 100%; the final one would repeat it.
        if (final_line && drawn_done_ == done_ && drawn_any_) return;
        std::fprintf(stderr, "[%s] %3d%% %s %s\n", label_.c_str(), int(frac * 100), stats,
                     note_.c_str());
    }
    drawn_any_ = true;
    drawn_done_ = done_;
    std::fflush(stderr);
}

}  // namespace gmf
