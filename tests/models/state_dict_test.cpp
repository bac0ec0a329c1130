// SPDX-License-Identifier: MIT
#include "gmf/models/state_dict.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <string>

#include "gmf/core/error.hpp"
#include "gmf/models/backbones/pointdsc.hpp"
#include "gmf/models/detail/bounded_read_adapter.hpp"
#include "gmf/models/detail/checkpoint_outline.hpp"
#include "models/torch_save_bytes.hpp"
#include "test_data.hpp"

namespace gmf::models {
namespace {

using test::TorchSavePickle;
using test::write_torch_save;
using ::testing::HasSubstr;

// The FormatError message of read_tensor_dict(path).
std::string read_error(const std::filesystem::path& path) {
    try {
        read_tensor_dict(path);
    } catch (const FormatError& e) {
        return e.what();
    }
    ADD_FAILURE() << "expected a FormatError reading " << path;
    return {};
}

struct TinyImpl : torch::nn::Module {
    TinyImpl() {
        scale = register_parameter("scale", torch::ones({1}));
        body = register_module(
            "body", torch::nn::Sequential(torch::nn::Linear(3, 2), torch::nn::BatchNorm1d(2)));
    }
    torch::Tensor scale;
    torch::nn::Sequential body{nullptr};
};

std::vector<std::string> keys_of(const TensorDict& d) {
    std::vector<std::string> keys;
    for (const auto& item : d) keys.push_back(item.first);
    return keys;
}

bool have_python_torch() {
    static const bool ok = std::system("/usr/bin/python3 -c 'import torch' >/dev/null 2>&1") == 0;
    return ok;
}

// Runs a Python script with Debian's python3-torch; returns its exit status.
int run_python(const std::filesystem::path& dir, const std::string& code) {
    const auto script = dir / "script.py";
    std::ofstream(script) << code;
    return std::system(("/usr/bin/python3 " + script.string() + " >/dev/null 2>&1").c_str());
}

#define GMF_REQUIRE_PYTHON_TORCH()                                                          \
    do {                                                                                    \
        if (!have_python_torch()) {                                                         \
            GTEST_SKIP() << "/usr/bin/python3 with torch not found (apt-get install "       \
                            "python3-torch); the Python interoperability is untested here"; \
        }                                                                                   \
    } while (0)

TEST(StateDict, KeysFollowPyTorchOrder) {
    auto tiny = std::make_shared<TinyImpl>();
    EXPECT_THAT(keys_of(state_dict(*tiny)),
                ::testing::ElementsAre("scale", "body.0.weight", "body.0.bias", "body.1.weight",
                                       "body.1.bias", "body.1.running_mean", "body.1.running_var",
                                       "body.1.num_batches_tracked"));
}

TEST(StateDict, RoundTripRestoresEveryTensorAndTheOutput) {
    const auto dir = test::scratch_dir();
    torch::manual_seed(1);
    PointDSC a(PointDSCOptions().num_layers(2).num_channels(16));
    {
        // Non-default BN statistics, so the round trip covers buffers too.
        torch::NoGradGuard no_grad;
        for (auto& b : a->buffers()) {
            if (b.is_floating_point()) b.uniform_(0.5, 1.5);
        }
    }
    save_state_dict(*a, dir / "w.pt");
    torch::manual_seed(2);
    PointDSC b(PointDSCOptions().num_layers(2).num_channels(16));
    load_state_dict(*b, dir / "w.pt");

    const TensorDict da = state_dict(*a);
    const TensorDict db = state_dict(*b);
    ASSERT_EQ(da.size(), db.size());
    for (size_t i = 0; i < da.size(); ++i) {
        EXPECT_TRUE(torch::equal(da[i].second, db[i].second)) << da[i].first;
    }
    a->eval();
    b->eval();
    const auto in = BackboneInput::from_points(torch::rand({1, 50, 3}), torch::rand({1, 50, 3}));
    torch::NoGradGuard no_grad;
    EXPECT_TRUE(torch::equal(a->forward(in).logits, b->forward(in).logits));
}

TEST(StateDict, MissingKeyNamesTheFileAndTheKey) {
    const auto dir = test::scratch_dir();
    auto tiny = std::make_shared<TinyImpl>();
    TensorDict d = state_dict(*tiny);
    d.erase(d.begin() + 2);  // body.0.bias
    write_tensor_dict(dir / "w.pt", d);
    try {
        load_state_dict(*tiny, dir / "w.pt");
        FAIL() << "expected FormatError";
    } catch (const FormatError& e) {
        EXPECT_THAT(e.what(), HasSubstr((dir / "w.pt").string()));
        EXPECT_THAT(e.what(), HasSubstr("missing key 'body.0.bias'"));
    }
}

TEST(StateDict, UnexpectedKeyAndShapeMismatchAreErrors) {
    const auto dir = test::scratch_dir();
    auto tiny = std::make_shared<TinyImpl>();
    TensorDict extra = state_dict(*tiny);
    extra.emplace_back("body.2.weight", torch::zeros({2}));
    try {
        load_state_dict(*tiny, extra, "extra.pt");
        FAIL() << "expected FormatError";
    } catch (const FormatError& e) {
        EXPECT_THAT(e.what(), HasSubstr("extra.pt"));
        EXPECT_THAT(e.what(), HasSubstr("unexpected key 'body.2.weight'"));
    }
    TensorDict wrong = state_dict(*tiny);
    wrong[1].second = torch::zeros({3, 2});  // body.0.weight is [2, 3]
    try {
        load_state_dict(*tiny, wrong, "wrong.pt");
        FAIL() << "expected FormatError";
    } catch (const FormatError& e) {
        EXPECT_THAT(e.what(), HasSubstr("wrong.pt: key 'body.0.weight': shape [3, 2] in the file, "
                                        "[2, 3] in the model"));
    }
}

TEST(StateDict, UnreadableOrForeignFilesAreClearErrors) {
    const auto dir = test::scratch_dir();
    EXPECT_THROW(read_tensor_dict(dir / "absent.pt"), IoError);

    std::ofstream(dir / "garbage.pt") << "this is not a pickle";
    try {
        read_tensor_dict(dir / "garbage.pt");
        FAIL() << "expected FormatError";
    } catch (const FormatError& e) {
        EXPECT_THAT(e.what(), HasSubstr((dir / "garbage.pt").string()));
    }

    c10::Dict<std::string, int64_t> ints;
    ints.insert("epoch", 3);
    const std::vector<char> bytes = torch::pickle_save(torch::IValue(ints));
    std::ofstream(dir / "ints.pt", std::ios::binary)
        .write(bytes.data(), static_cast<long>(bytes.size()));
    try {
        read_tensor_dict(dir / "ints.pt");
        FAIL() << "expected FormatError";
    } catch (const FormatError& e) {
        EXPECT_THAT(e.what(), HasSubstr("key 'epoch' holds a Int, expected a tensor"));
    }
}

TEST(StateDict, ReadsTheTorchSaveLayoutOfAPlainDict) {
    const auto dir = test::scratch_dir();
    write_torch_save(
        dir / "plain.pt",
        TorchSavePickle().dict().str("w").tensor("0", 3).str("b").tensor("1", 2).end_items().done(),
        {{"0", {0.5f, 1.0f, 2.0f}}, {"1", {3.0f, 4.0f}}});
    const TensorDict d = read_tensor_dict(dir / "plain.pt");
    ASSERT_EQ(d.size(), 2u);
    EXPECT_EQ(d[0].first, "w");
    EXPECT_TRUE(torch::equal(d[0].second, torch::tensor({0.5f, 1.0f, 2.0f})));
    EXPECT_EQ(d[1].first, "b");
    EXPECT_TRUE(torch::equal(d[1].second, torch::tensor({3.0f, 4.0f})));
}

// Issue 21: a record shorter than the storage its header declares used to be accepted, and the
// tensor then read past the record's buffer.
TEST(StateDict, ARecordShorterThanItsDeclaredStorageIsAFormatErrorNamingTheTensor) {
    const auto dir = test::scratch_dir();
    write_torch_save(
        dir / "short.pt",
        TorchSavePickle().dict().str("w").tensor("0", 3).str("b").tensor("1", 2).end_items().done(),
        {{"0", {0.5f, 1.0f, 2.0f}}, {"1", {3.0f}}});
    const std::string message = read_error(dir / "short.pt");
    EXPECT_THAT(message, HasSubstr((dir / "short.pt").string() + ": tensor 'b'"));
    EXPECT_THAT(message, HasSubstr("declares 8 bytes, its data record holds 4"));
}

TEST(StateDict, AViewPastItsStorageIsAnErrorNotARead) {
    const auto dir = test::scratch_dir();
    write_torch_save(dir / "view.pt",
                     TorchSavePickle().dict().str("w").tensor_view("0", 3, 2, 3).end_items().done(),
                     {{"0", {0.5f, 1.0f, 2.0f}}});
    // LibTorch's own set_ or our check refuses it; either way a FormatError naming the file.
    EXPECT_THAT(read_error(dir / "view.pt"), HasSubstr((dir / "view.pt").string()));
    // The same view inside the storage reads.
    write_torch_save(dir / "inside.pt",
                     TorchSavePickle().dict().str("w").tensor_view("0", 3, 1, 2).end_items().done(),
                     {{"0", {0.5f, 1.0f, 2.0f}}});
    const TensorDict d = read_tensor_dict(dir / "inside.pt");
    ASSERT_EQ(d.size(), 1u);
    EXPECT_TRUE(torch::equal(d[0].second, torch::tensor({1.0f, 2.0f})));
}

TEST(StateDict, ATruncatedRecordOfARealCheckpointIsRefused) {
    const auto dir = test::scratch_dir();
    PointDSC model(PointDSCOptions().num_layers(2).num_channels(16));
    save_state_dict(*model, dir / "full.pt");
    // Rewrite the archive with one storage record cut to 2 bytes (the reproduction).
    caffe2::serialize::PyTorchStreamReader reader((dir / "full.pt").string());
    caffe2::serialize::PyTorchStreamWriter writer((dir / "cut.pt").string());
    std::string cut;
    for (const std::string& name : reader.getAllRecords()) {
        if (name == ".data/version") continue;  // the writer adds its own
        auto [data, size] = reader.getRecord(name);
        if (cut.empty() && name.rfind("data/", 0) == 0 && size > 64) {
            cut = name;
            size = 2;
        }
        writer.writeRecord(name, data.get(), size);
    }
    writer.writeEndOfFile();
    ASSERT_FALSE(cut.empty());
    const std::string message = read_error(dir / "cut.pt");
    EXPECT_THAT(message, HasSubstr("its data record holds 2"));
    EXPECT_THAT(message, HasSubstr("(a truncated or altered file)"));
    PointDSC other(PointDSCOptions().num_layers(2).num_channels(16));
    EXPECT_THROW(load_state_dict(*other, dir / "cut.pt"), FormatError);
    EXPECT_NO_THROW(load_state_dict(*other, dir / "full.pt"));
}

// fuzz_checkpoint's finding: LibTorch's MemoryReadAdapter copied any range miniz asked for, and a
// zip whose end record points past the file made it read beyond the buffer. The corpus keeps
// that input (fuzz/corpus/checkpoint/central_directory_past_the_end.pt) for the ASan build.
TEST(StateDict, TheZipReaderNeverReadsPastTheBytes) {
    const std::string bytes = "0123456789";
    const detail::BoundedReadAdapter in(bytes);
    char buf[16] = {};
    EXPECT_EQ(in.size(), 10u);
    EXPECT_EQ(in.read(4, buf, 3), 3u);
    EXPECT_EQ(std::string(buf, 3), "456");
    EXPECT_EQ(in.read(8, buf, 16), 2u);  // clipped to the end
    EXPECT_EQ(std::string(buf, 2), "89");
    EXPECT_EQ(in.read(10, buf, 4), 0u);
    EXPECT_EQ(in.read(1ull << 40, buf, 4), 0u);
    const auto corpus = std::filesystem::path(GMF_SOURCE_DIR) / "fuzz" / "corpus" / "checkpoint" /
                        "central_directory_past_the_end.pt";
    EXPECT_THAT(read_error(corpus), HasSubstr("central_directory_past_the_end.pt"));
}

// fuzz_checkpoint's finding: LibTorch's unpickler reserves a string of its declared length before
// reading it (2.6 GB from a 1.3 KB file); the reader refuses such a pickle first.
TEST(StateDict, AStringLongerThanThePickleIsRefusedBeforeUnpickling) {
    const auto dir = test::scratch_dir();
    const std::string huge = std::string("X") + "\xff\xff\xff\x7f" + "abc";
    write_torch_save(dir / "long.pt", TorchSavePickle().dict().raw(huge).end_items().done(), {});
    EXPECT_THAT(read_error(dir / "long.pt"),
                HasSubstr("long.pt: data.pkl: a value at byte 6 declares 2147483647 bytes"));
    EXPECT_EQ(detail::pickle_length_error(TorchSavePickle().dict().str("w").tensor("0", 3)
                                              .end_items().done()),
              "");
    const auto corpus = std::filesystem::path(GMF_SOURCE_DIR) / "fuzz" / "corpus" / "checkpoint" /
                        "string_longer_than_the_pickle.pt";
    EXPECT_THAT(read_error(corpus), HasSubstr("string_longer_than_the_pickle.pt"));
    // LibTorch's unpickler does not check its stack (fuzz_checkpoint: a read at address -8): a
    // pickle that pops more than it pushed is refused before it runs.
    write_torch_save(dir / "pops.pt", TorchSavePickle().raw("a").done(), {});
    EXPECT_THAT(read_error(dir / "pops.pt"), HasSubstr("pops.pt: data.pkl is not a well-formed"));
    EXPECT_THAT(read_error(corpus.parent_path() / "unpickler_stack_underflow.pt"),
                HasSubstr("unpickler_stack_underflow.pt"));
    // The unpickler's type-tag parser throws an exception that is no c10::Error.
    EXPECT_THAT(read_error(corpus.parent_path() / "unknown_type_tag.pt"),
                HasSubstr("unknown_type_tag.pt: "));
}

TEST(StateDict, NonFiniteWeightsAreAFormatErrorNamingTheTensor) {
    const auto dir = test::scratch_dir();
    write_torch_save(
        dir / "nan.pt",
        TorchSavePickle().dict().str("w").tensor("0", 3).str("b").tensor("1", 2).end_items().done(),
        {{"0", {0.5f, 1.0f, 2.0f}}, {"1", {std::nanf(""), INFINITY}}});
    EXPECT_THAT(read_error(dir / "nan.pt"),
                HasSubstr((dir / "nan.pt").string() +
                          ": tensor 'b': 2 of its 2 values are NaN or Inf"));
}

// model_best.pkl of the reference project: torch.save(model.state_dict()).
TEST(StateDict, AReferenceCheckpointSaysOrderedDictAndPrintsItsConversion) {
    const auto dir = test::scratch_dir();
    const auto path = dir / "model_best.pkl";
    write_torch_save(path,
                     TorchSavePickle().ordered_dict().str("w").tensor("0", 3).end_items().done(),
                     {{"0", {1.0f, 2.0f, 3.0f}}});
    const std::string message = read_error(path);
    EXPECT_THAT(message, HasSubstr(path.string() + ": holds an OrderedDict (what "
                                                   "torch.save(model.state_dict()) writes)"));
    EXPECT_THAT(message, HasSubstr("LibTorch 1.13 cannot unpickle"));
    EXPECT_THAT(message,
                HasSubstr("with: /usr/bin/python3 -c \"import torch; torch.save(dict(torch.load('" +
                          path.string() + "', map_location='cpu')), '" +
                          (dir / "model_best_plain.pt").string() + "')\""));

    // An empty OrderedDict unpickles to None instead of failing: the same diagnosis.
    write_torch_save(dir / "empty.pkl", TorchSavePickle().ordered_dict().raw("u").done(), {});
    EXPECT_THAT(read_error(dir / "empty.pkl"), HasSubstr("holds an OrderedDict"));
}

TEST(StateDict, NestedCheckpointsGetTheConversionForTheirNesting) {
    const auto dir = test::scratch_dir();
    // {'epoch': 7, 'state_dict': OrderedDict(w=tensor)}
    write_torch_save(dir / "ckpt.pth",
                     TorchSavePickle()
                         .dict()
                         .str("epoch")
                         .small_int(7)
                         .str("state_dict")
                         .ordered_dict()
                         .str("w")
                         .tensor("0", 3)
                         .end_items()
                         .end_items()
                         .done(),
                     {{"0", {1.0f, 2.0f, 3.0f}}});
    const std::string nested = read_error(dir / "ckpt.pth");
    EXPECT_THAT(nested, HasSubstr("holds an OrderedDict under ['state_dict']"));
    EXPECT_THAT(nested, HasSubstr("torch.save(dict(torch.load('" + (dir / "ckpt.pth").string() +
                                  "', map_location='cpu')['state_dict']), '"));

    // {'model': {'w': tensor}}: a plain dict, nested.
    write_torch_save(dir / "wrapped.pt",
                     TorchSavePickle()
                         .dict()
                         .str("model")
                         .dict()
                         .str("w")
                         .tensor("0", 3)
                         .end_items()
                         .end_items()
                         .done(),
                     {{"0", {1.0f, 2.0f, 3.0f}}});
    const std::string wrapped = read_error(dir / "wrapped.pt");
    EXPECT_THAT(wrapped, HasSubstr("keeps its tensors under ['model']"));
    EXPECT_THAT(wrapped, HasSubstr("torch.save(torch.load('" + (dir / "wrapped.pt").string() +
                                   "', map_location='cpu')['model'], '"));
}

TEST(StateDict, ReadsAPlainDictSavedByPython) {
    GMF_REQUIRE_PYTHON_TORCH();
    const auto dir = test::scratch_dir();
    ASSERT_EQ(run_python(dir,
                         "import torch\n"
                         "torch.save({'w': torch.arange(6.).reshape(2, 3) / 4, "
                         "'n': torch.tensor(7)}, '" +
                             (dir / "plain.pt").string() + "')\n"),
              0);
    const TensorDict d = read_tensor_dict(dir / "plain.pt");
    ASSERT_EQ(d.size(), 2u);
    EXPECT_EQ(d[0].first, "w");
    EXPECT_TRUE(torch::equal(d[0].second, torch::arange(6.0f).reshape({2, 3}) / 4));
    EXPECT_EQ(d[1].first, "n");
    EXPECT_EQ(d[1].second.item<int64_t>(), 7);
}

TEST(StateDict, OrderedDictSaysSoAndItsConversionCommandWorks) {
    GMF_REQUIRE_PYTHON_TORCH();
    const auto dir = test::scratch_dir();
    // What the reference project's model_best.pkl is: torch.save(model.state_dict()).
    ASSERT_EQ(run_python(dir,
                         "import torch\n"
                         "torch.manual_seed(0)\n"
                         "m = torch.nn.Linear(3, 2)\n"
                         "torch.save(m.state_dict(), '" +
                             (dir / "model_best.pkl").string() +
                             "')\n"
                             "torch.save(dict(m.state_dict()), '" +
                             (dir / "expected.pt").string() + "')\n"),
              0);
    std::string message;
    try {
        read_tensor_dict(dir / "model_best.pkl");
        FAIL() << "expected FormatError";
    } catch (const FormatError& e) {
        message = e.what();
    }
    EXPECT_THAT(message, HasSubstr((dir / "model_best.pkl").string()));
    EXPECT_THAT(message, HasSubstr("OrderedDict"));
    const std::string marker = "with: ";
    const auto at = message.find(marker);
    ASSERT_NE(at, std::string::npos) << message;
    const std::string command = message.substr(at + marker.size());
    EXPECT_THAT(command, HasSubstr("/usr/bin/python3 -c"));

    ASSERT_EQ(std::system((command + " >/dev/null 2>&1").c_str()), 0) << command;
    torch::nn::Linear linear(3, 2);
    load_state_dict(*linear, dir / "model_best_plain.pt");
    const TensorDict expected = read_tensor_dict(dir / "expected.pt");
    ASSERT_EQ(expected.size(), 2u);
    EXPECT_TRUE(torch::equal(linear->weight, expected[0].second));
    EXPECT_TRUE(torch::equal(linear->bias, expected[1].second));
}

}  // namespace
}  // namespace gmf::models
