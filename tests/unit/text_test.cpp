// Issue 13: the encodings that keep input strings as data in what toonkit writes.
#include "toonkit/util/text.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <nlohmann/json.hpp>
#include <vector>

#include "toonkit/util/stream_copy.h"

using namespace toonkit;

namespace {

const std::vector<std::string> kHostile = {
    "Box'''+__import__('os').system('touch pwned')+r'''",
    "a\nb",
    "a\rb",
    "a\r\nb",
    "a\xe2\x80\xa8"
    "b",
    "a\xe2\x80\xa9"
    "b",
    "a\x0b\x0c\x1c\x1d\x1e\x85"
    "b",
    "*/ /* // #fopen",
    "<script>alert(1)</script>",
    "\xff\xfe\xc3",
    std::string("nul\0byte", 8),
    "\xe5\x90\x8d\xe5\x89\x8d \xf0\x9f\x8e\xa8",
};

bool printableAscii(const std::string& s) {
    for (char c : s)
        if (c < 0x20 || c >= 0x7F) return false;
    return true;
}

}  // namespace

TEST(Text, CommentTextIsOneLineOfPrintableAscii) {
    for (const auto& s : kHostile) {
        std::string c = commentText(s);
        EXPECT_TRUE(printableAscii(c)) << c;
        EXPECT_EQ(c.front(), '"');
        EXPECT_EQ(c.back(), '"');
    }
}

TEST(Text, CommentTextReadsBackAsTheName) {
    const std::string name = "B\xc3\xb4x \xe5\x90\x8d\nline";
    EXPECT_EQ(nlohmann::json::parse(commentText(name)).get<std::string>(), name);
    EXPECT_EQ(commentText("plain"), "\"plain\"");
}

TEST(Text, InvalidUtf8IsReplaced) {
    EXPECT_EQ(validUtf8("a\xff"
                        "b"),
              "a\xef\xbf\xbd"
              "b");
    EXPECT_EQ(validUtf8("\xe5\x90\x8d"), "\xe5\x90\x8d");
}

TEST(Text, Base64MatchesRfc4648) {
    EXPECT_EQ(base64Encode(""), "");
    EXPECT_EQ(base64Encode("f"), "Zg==");
    EXPECT_EQ(base64Encode("fo"), "Zm8=");
    EXPECT_EQ(base64Encode("foo"), "Zm9v");
    EXPECT_EQ(base64Encode("foobar"), "Zm9vYmFy");
    EXPECT_EQ(base64Encode("\xff\xfe\xfd"), "//79");
}

TEST(Text, TruncateNeverCutsASequence) {
    const std::string s = "ab\xe5\x90\x8d\xe5\x89\x8d";  // 2 + 3 + 3 bytes
    EXPECT_EQ(truncateUtf8(s, 8), s);
    EXPECT_EQ(truncateUtf8(s, 7), "ab\xe5\x90\x8d");
    EXPECT_EQ(truncateUtf8(s, 5), "ab\xe5\x90\x8d");
    EXPECT_EQ(truncateUtf8(s, 4), "ab");
    EXPECT_EQ(truncateUtf8(s, 2), "ab");
}

TEST(Text, FileNameStemIsShortAndPlain) {
    EXPECT_EQ(fileNameStem("Flat Toon", 100), "Flat_Toon");
    EXPECT_EQ(fileNameStem("", 100), "_");
    EXPECT_EQ(fileNameStem("../..", 100), "_____");
    std::string s = fileNameStem(std::string(300, 'x') + "\n", 100);
    EXPECT_EQ(s.size(), 100u);
    for (const auto& h : kHostile)
        EXPECT_EQ(fileNameStem(h, 100).find_first_not_of(
                      "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_"),
                  std::string::npos);
}

TEST(Text, ShortHashIsStableAndDiffers) {
    EXPECT_EQ(shortHash("a"), shortHash("a"));
    EXPECT_NE(shortHash("a"), shortHash("b"));
    EXPECT_EQ(shortHash("a").size(), 8u);
    EXPECT_EQ(fnv1a64(""), 14695981039346656037ull);  // FNV-1a's offset basis
    EXPECT_EQ(fnv1a64("a"), 0xaf63dc4c8601ec8cull);   // the published test vector
}

TEST(Text, CouldBeFilePath) {
    EXPECT_TRUE(couldBeFilePath("materials/ball.json"));
    EXPECT_TRUE(couldBeFilePath("a=b/c.json"));
    EXPECT_FALSE(couldBeFilePath(""));
    EXPECT_FALSE(couldBeFilePath(std::string(256, 'x') + "=ball.json"));
    EXPECT_TRUE(couldBeFilePath("dir/" + std::string(255, 'x')));
    EXPECT_FALSE(couldBeFilePath(std::string("a\0b", 3)));
    EXPECT_FALSE(couldBeFilePath(std::string(4096, 'x')));
}

// The streamed copy (util/stream_copy.h) copies exactly the words asked for, whatever the
// alignment of either end and the count, and touches nothing past them.
TEST(StreamCopy, CopiesExactlyTheWordsAtAnyAlignment) {
    std::vector<uint32_t> in(200), out(220);
    for (size_t i = 0; i < in.size(); ++i) in[i] = static_cast<uint32_t>(i * 2654435761u);
    for (size_t from : {0, 1, 3, 7}) {
        for (size_t to : {0, 1, 5, 8}) {
            for (size_t n : {0, 1, 7, 8, 9, 31, 64, 150}) {
                std::fill(out.begin(), out.end(), 0xdeadbeefu);
                toonkit::streamCopy(in.data() + from, n, out.data() + to);
                toonkit::streamFence();
                for (size_t i = 0; i < out.size(); ++i) {
                    const bool inside = i >= to && i < to + n;
                    ASSERT_EQ(out[i], inside ? in[from + i - to] : 0xdeadbeefu)
                        << "from " << from << ", to " << to << ", n " << n << ", word " << i;
                }
            }
        }
    }
}
