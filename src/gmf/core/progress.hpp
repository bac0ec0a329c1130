// SPDX-License-Identifier: MIT
// Progress of long work (spec of the project: a bar with rate and ETA on a terminal, plain log lines
// otherwise). Writes to stderr only, so stdout stays machine-readable. Not thread-safe: call tick()
// from one thread.
#pragma once

#include <chrono>
#include <cstddef>
#include <string>

namespace gmf {

class Progress {
public:
    // total = number of steps; label is printed in front (e.g. "synth", "evaluate").
    Progress(std::string label, std::size_t total, bool enabled = true);
    ~Progress();

    // Advance by `n` steps; `note` is shown after the bar (e.g. "loss 0.31").
    void tick(std::size_t n = 1, const std::string& note = {});
    void finish();

private:
    void draw(bool final_line);

    std::string label_;
    std::size_t total_;
    std::size_t done_ = 0;
    bool enabled_;
    bool tty_;
    bool finished_ = false;
    bool drawn_any_ = false;    // a line was written
    std::size_t drawn_done_ = 0;  // the count it showed
    std::string note_;
    std::chrono::steady_clock::time_point start_;
    std::chrono::steady_clock::time_point last_draw_;
};

}  // namespace gmf
