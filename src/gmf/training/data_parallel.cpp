// SPDX-License-Identifier: MIT
#include "gmf/training/data_parallel.hpp"

#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>

#include <cstdlib>
#include <exception>
#include <vector>

#include "gmf/core/error.hpp"

namespace gmf::training {

namespace {

// An environment variable as an int; `fallback` when unset.
int int_from_environment(const char* name, int fallback) {
    const char* v = std::getenv(name);
    if (v == nullptr || *v == '\0') return fallback;
    char* end = nullptr;
    const long n = std::strtol(v, &end, 10);
    if (*end != '\0' || n < 0 || n > 1000000) {
        throw InvalidArgument(std::string(name) + "='" + v + "': expected a non-negative integer");
    }
    return static_cast<int>(n);
}

// c10d's errors carry a C++ backtrace after their first line; a user needs the first line.
std::string first_line_of(const std::exception& e) {
    const std::string what = e.what();
    return what.substr(0, what.find('\n'));
}

}  // namespace

DataParallelOptions DataParallelOptions::from_environment() {
    DataParallelOptions o;
    o.rank = int_from_environment("RANK", o.rank);
    o.world_size = int_from_environment("WORLD_SIZE", o.world_size);
    if (const char* addr = std::getenv("MASTER_ADDR"); addr != nullptr && *addr != '\0') {
        o.master_addr = addr;
    }
    o.master_port = int_from_environment("MASTER_PORT", o.master_port);
    return o;
}

void DataParallelOptions::validate() const {
    require(world_size >= 1, "DataParallelOptions.world_size = ", world_size, ": must be >= 1");
    require(rank >= 0 && rank < world_size, "DataParallelOptions.rank = ", rank,
            ": must be in [0, world_size = ", world_size, ")");
    require(!master_addr.empty(), "DataParallelOptions.master_addr: empty");
    require(master_port > 0 && master_port < 65536, "DataParallelOptions.master_port = ",
            master_port, ": must be in 1..65535");
    require(timeout.count() > 0, "DataParallelOptions.timeout: must be positive");
}

struct DataParallel::Group {
    c10::intrusive_ptr<c10d::TCPStore> store;
    c10::intrusive_ptr<c10d::ProcessGroupGloo> group;
};

DataParallel::DataParallel(const DataParallelOptions& options) : options_(options) {
    options_.validate();
    if (!options_.distributed()) return;
    const std::string where = options_.master_addr + ":" + std::to_string(options_.master_port);
    try {
        c10d::TCPStoreOptions store;
        store.port = static_cast<std::uint16_t>(options_.master_port);
        store.isServer = options_.rank == 0;
        store.numWorkers = static_cast<std::size_t>(options_.world_size);
        store.timeout = options_.timeout;
        auto pg = c10d::ProcessGroupGloo::Options::create(options_.timeout);
        // Loopback for a local run, else the interface that reaches the master.
        pg->devices.push_back(
            options_.master_addr == "127.0.0.1" || options_.master_addr == "localhost"
                ? c10d::ProcessGroupGloo::createDeviceForHostname("127.0.0.1")
                : c10d::ProcessGroupGloo::createDefaultDevice());
        group_ = std::make_unique<Group>();
        group_->store = c10::make_intrusive<c10d::TCPStore>(options_.master_addr, store);
        group_->group = c10::make_intrusive<c10d::ProcessGroupGloo>(
            group_->store, options_.rank, options_.world_size, pg);
    } catch (const std::exception& e) {
        throw IoError("data-parallel rank " + std::to_string(options_.rank) + " of " +
                      std::to_string(options_.world_size) + ": no rendezvous at " + where +
                      " within " + std::to_string(options_.timeout.count()) +
                      " ms (every rank started, with the same MASTER_ADDR and MASTER_PORT?): " +
                      first_line_of(e));
    }
}

DataParallel::~DataParallel() = default;

namespace {

// Runs one collective; a peer that has gone away becomes an IoError naming this rank.
template <class Call>
void collective(const DataParallelOptions& o, const char* what, Call&& call) {
    try {
        call()->wait(o.timeout);
    } catch (const std::exception& e) {
        throw IoError("data-parallel rank " + std::to_string(o.rank) + " of " +
                      std::to_string(o.world_size) + ": " + what + " failed (a rank stopped or " +
                      "did not answer within " + std::to_string(o.timeout.count()) +
                      " ms): " + first_line_of(e));
    }
}

}  // namespace

void DataParallel::broadcast(torch::nn::Module& module) {
    if (!group_) return;
    torch::NoGradGuard no_grad;
    std::vector<torch::Tensor> tensors;
    for (const auto& p : module.parameters()) tensors.push_back(p);
    for (const auto& b : module.buffers()) tensors.push_back(b);
    if (tensors.empty()) return;
    // One flat copy per dtype would be faster; a broadcast happens once a run.
    for (auto& t : tensors) {
        std::vector<torch::Tensor> one = {t.is_contiguous() ? t : t.contiguous()};
        collective(options_, "broadcast", [&] { return group_->group->broadcast(one); });
        if (!one[0].is_same(t)) t.copy_(one[0]);
    }
}

void DataParallel::average_gradients(torch::nn::Module& module) {
    if (!group_) return;
    torch::NoGradGuard no_grad;
    std::vector<torch::Tensor> params;
    for (const auto& p : module.parameters()) {
        if (p.requires_grad()) params.push_back(p);
    }
    if (params.empty()) return;
    std::vector<torch::Tensor> flat_parts;
    flat_parts.reserve(params.size());
    for (const auto& p : params) {
        flat_parts.push_back(p.grad().defined() ? p.grad().reshape({-1}).to(torch::kFloat32)
                                                : torch::zeros({p.numel()}, torch::kFloat32));
    }
    std::vector<torch::Tensor> flat = {torch::cat(flat_parts)};
    collective(options_, "gradient all-reduce", [&] { return group_->group->allreduce(flat); });
    flat[0].div_(static_cast<double>(options_.world_size));
    int64_t offset = 0;
    for (auto& p : params) {
        const int64_t n = p.numel();
        const torch::Tensor mean = flat[0].narrow(0, offset, n).view(p.sizes()).to(p.dtype());
        if (p.grad().defined()) {
            p.mutable_grad().copy_(mean);
        } else {
            p.mutable_grad() = mean.clone();
        }
        offset += n;
    }
}

double DataParallel::mean(double value) {
    if (!group_) return value;
    std::vector<torch::Tensor> one = {torch::full({1}, value, torch::kFloat64)};
    collective(options_, "all-reduce", [&] { return group_->group->allreduce(one); });
    return one[0].item<double>() / options_.world_size;
}

}  // namespace gmf::training
