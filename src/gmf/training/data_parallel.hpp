// SPDX-License-Identifier: MIT
// Data-parallel training over processes (issue 19 item 1) on the engine LibTorch ships: c10d's
// ProcessGroupGloo on CPU, met through a TCPStore, with torchrun's conventions (RANK,
// WORLD_SIZE, MASTER_ADDR, MASTER_PORT). LibTorch 1.13 has no C++ DistributedDataParallel
// (docs/toolchain.md §1), so the two things it would do are here:
// - every rank starts from rank 0's parameters and buffers (`broadcast`), and
// - before each optimiser step the gradients become their mean over the ranks
//   (`average_gradients`: all of them flattened into one buffer, so one all-reduce a step).
// With the same seed and global batch, W ranks on B / W sets each then take the steps one process
// takes on B (the mean of equal-sized shards' mean losses is the global mean).
//
// A rank that does not arrive, or dies, ends the others' calls with IoError naming the rank and
// the rendezvous address after `timeout`: never a hang.
#pragma once

#include <torch/torch.h>

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>

namespace gmf::training {

struct DataParallelOptions {
    int rank = 0;
    int world_size = 1;
    std::string master_addr = "127.0.0.1";  // rank 0's host; rank 0 serves the store there
    int master_port = 29500;
    std::chrono::milliseconds timeout = std::chrono::minutes(5);

    // RANK, WORLD_SIZE, MASTER_ADDR and MASTER_PORT as torchrun sets them, each absent one its
    // default (so a plain run is one process). InvalidArgument naming a variable that is not a
    // number.
    static DataParallelOptions from_environment();
    bool distributed() const { return world_size > 1; }
    void validate() const;  // InvalidArgument naming the field
};

class DataParallel {
   public:
    // The rendezvous: returns once every rank has joined (IoError after `timeout` otherwise).
    // With world_size 1 no store or group is made and every call below is a no-op.
    explicit DataParallel(const DataParallelOptions& options);
    ~DataParallel();
    DataParallel(const DataParallel&) = delete;
    DataParallel& operator=(const DataParallel&) = delete;

    int rank() const { return options_.rank; }
    int world_size() const { return options_.world_size; }
    bool is_main() const { return options_.rank == 0; }  // the rank that writes files

    // Rank 0's parameters and buffers, copied into every rank's `module`.
    void broadcast(torch::nn::Module& module);
    // Each trainable parameter's gradient becomes the mean over the ranks; a rank on which a
    // parameter got no gradient contributes zeros for it. Frozen parameters are left alone.
    void average_gradients(torch::nn::Module& module);
    // The mean of a value over the ranks (a step's loss, for the log).
    double mean(double value);

   private:
    struct Group;
    DataParallelOptions options_;
    std::unique_ptr<Group> group_;
};

}  // namespace gmf::training
