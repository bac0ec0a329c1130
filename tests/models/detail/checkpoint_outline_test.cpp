// SPDX-License-Identifier: MIT
#include "gmf/models/detail/checkpoint_outline.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdio>
#include <string>

#include "models/torch_save_bytes.hpp"

namespace gmf::models::detail {
namespace {

using test::TorchSavePickle;
using ::testing::ElementsAre;

TEST(CheckpointOutline, FlatStateDictIsAnOrderedDictAtTheRoot) {
    const std::string p = TorchSavePickle()
                              .ordered_dict()
                              .str("w")
                              .tensor("0", 3)
                              .str("b")
                              .tensor("1", 2)
                              .end_items()
                              .done();
    const auto where = locate_weights_in_pickle(p);
    ASSERT_TRUE(where);
    EXPECT_TRUE(where->ordered_dict);
    EXPECT_TRUE(where->keys.empty());
}

TEST(CheckpointOutline, TheHooksOrderedDictInsideATensorDoesNotCount) {
    // A plain dict of tensors: each tensor's arguments carry an empty OrderedDict.
    const std::string p = TorchSavePickle().dict().str("w").tensor("0", 3).end_items().done();
    const auto where = locate_weights_in_pickle(p);
    ASSERT_TRUE(where);
    EXPECT_FALSE(where->ordered_dict);
    EXPECT_TRUE(where->keys.empty());
}

TEST(CheckpointOutline, NestedStateDictIsFoundByItsKeyAndPreferredOverOtherOrderedDicts) {
    // {'epoch': 7, 'optimizer': OrderedDict(lr=1), 'state_dict': OrderedDict(w=tensor)}
    const std::string p = TorchSavePickle()
                              .dict()
                              .str("epoch")
                              .small_int(7)
                              .str("optimizer")
                              .ordered_dict()
                              .str("lr")
                              .small_int(1)
                              .end_items()
                              .str("state_dict")
                              .ordered_dict()
                              .str("w")
                              .tensor("0", 3)
                              .end_items()
                              .end_items()
                              .done();
    const auto where = locate_weights_in_pickle(p);
    ASSERT_TRUE(where);
    EXPECT_TRUE(where->ordered_dict);
    EXPECT_THAT(where->keys, ElementsAre("state_dict"));
}

TEST(CheckpointOutline, PlainDictNestedTwoLevelsDown) {
    const std::string p = TorchSavePickle()
                              .dict()
                              .str("checkpoint")
                              .dict()
                              .str("model")
                              .dict()
                              .str("w")
                              .tensor("0", 3)
                              .end_items()
                              .end_items()
                              .end_items()
                              .done();
    const auto where = locate_weights_in_pickle(p);
    ASSERT_TRUE(where);
    EXPECT_FALSE(where->ordered_dict);
    EXPECT_THAT(where->keys, ElementsAre("checkpoint", "model"));
}

TEST(CheckpointOutline, UnknownOpcodesAndTruncationGiveNothing) {
    EXPECT_FALSE(locate_weights_in_pickle(std::string("\x80\x02\xff.")));
    const std::string p = TorchSavePickle().ordered_dict().str("w").tensor("0", 3).done();
    EXPECT_FALSE(locate_weights_in_pickle(p.substr(0, p.size() / 2)));
    EXPECT_FALSE(locate_weights(std::string("not a checkpoint")));
}

TEST(CheckpointOutline, LegacyFormatObjectFollowsThreeHeaderPickles) {
    const std::string magic = "\x80\x02\x8a\x0a\x6c\xfc\x9c\x46\xf9\x20\x6a\xa8\x50\x19.";
    const std::string protocol = "\x80\x02M\xe9\x03.";  // 1001
    const std::string sys_info =
        TorchSavePickle().dict().str("little_endian").raw("\x88").end_items().done();
    const std::string object =
        TorchSavePickle().ordered_dict().str("w").tensor("0", 3).end_items().done();
    const std::string file = magic + protocol + sys_info + object + "storage keys and data";
    EXPECT_TRUE(is_legacy_torch_save(file));
    EXPECT_FALSE(is_legacy_torch_save(object));
    const auto where = locate_weights(file);
    ASSERT_TRUE(where);
    EXPECT_TRUE(where->ordered_dict);
    EXPECT_TRUE(where->keys.empty());
}

TEST(CheckpointOutline, ConversionCommandQuotesForPythonAndTheShell) {
    EXPECT_EQ(conversion_command("/w/model_best.pkl", "/w/model_best_plain.pt", {{}, true}),
              "/usr/bin/python3 -c \"import torch; torch.save(dict(torch.load("
              "'/w/model_best.pkl', map_location='cpu')), '/w/model_best_plain.pt')\"");
    EXPECT_EQ(conversion_command("a.pt", "b.pt", {{"state_dict"}, false}),
              "/usr/bin/python3 -c \"import torch; torch.save(torch.load('a.pt', "
              "map_location='cpu')['state_dict'], 'b.pt')\"");
    EXPECT_EQ(
        conversion_command("it's $HOME.pt", "o.pt", {{}, true}),
        "/usr/bin/python3 -c \"import torch; torch.save(dict(torch.load('it\\\\'s \\$HOME.pt', "
        "map_location='cpu')), 'o.pt')\"");
    EXPECT_EQ(keys_string({"a", "b"}), "['a']['b']");
}

TEST(CheckpointOutline, TheShellHandsPythonTheIntendedCode) {
    const std::string command = conversion_command("it's $HOME \\ \"x\".pt", "o.pt", {{"k"}, true});
    const std::string prefix = "/usr/bin/python3 -c ";
    ASSERT_EQ(command.rfind(prefix, 0), 0u) << command;
    // printf receives the argument Python would.
    FILE* pipe = popen(("printf %s " + command.substr(prefix.size())).c_str(), "r");
    ASSERT_NE(pipe, nullptr);
    std::string code;
    char buf[256];
    while (const size_t n = fread(buf, 1, sizeof buf, pipe)) code.append(buf, n);
    ASSERT_EQ(pclose(pipe), 0);
    EXPECT_EQ(code,
              "import torch; torch.save(dict(torch.load('it\\'s $HOME \\\\ \"x\".pt', "
              "map_location='cpu')['k']), 'o.pt')");
}

}  // namespace
}  // namespace gmf::models::detail
