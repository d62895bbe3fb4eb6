#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <cmath>
#include <fstream>
#include <limits>

#include "testing.h"
#include "util/error.h"
#include "util/files.h"
#include "util/json_io.h"
#include "util/option_check.h"
#include "util/sha256.h"
#include "util/statistics.h"

namespace defrecon {
namespace {

TEST(Sha256, KnownVectors) {
  // FIPS 180-2 examples, including the two-block padding case.
  EXPECT_EQ(Sha256Hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(Sha256Hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(Sha256Hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(Sha256Hex(std::string(1000000, 'a')),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

// A file is hashed in 1 MiB pieces: across piece boundaries it matches the whole string's hash
// (the FIPS one-million-'a' vector, plus one more piece), and a missing file names itself.
TEST(Sha256, FilesHashLikeTheirContents) {
  testing::TempDir dir;
  WriteFileAtomic(dir / "a", std::string(1000000, 'a'));
  EXPECT_EQ(Sha256OfFile(dir / "a"),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
  const std::string big(3 * (1 << 20) + 17, 'x');
  WriteFileAtomic(dir / "big", big);
  EXPECT_EQ(Sha256OfFile(dir / "big"), Sha256Hex(big));
  try {
    Sha256OfFile(dir / "missing");
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("missing: cannot open"), std::string::npos) << e.what();
  }
}

TEST(OptionCheck, NamesTheStructTheOptionAndWhatWasExpected) {
  try {
    CheckAtLeast("MatchOptions", "checks", 0, 1);
    ADD_FAILURE() << "0 accepted";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "MatchOptions: checks: expected at least 1, got 0");
  }
  EXPECT_NO_THROW(CheckAtLeast("O", "f", 1, 1));
  EXPECT_NO_THROW(CheckInRange("O", "f", 0.5, 0, 1));
  EXPECT_THROW(CheckInRange("O", "f", 1.5, 0, 1), Error);
  EXPECT_THROW(CheckPositive("O", "f", 0), Error);
  // NaN and infinities fail every range, and CheckFinite.
  for (double v : {std::nan(""), HUGE_VAL, -HUGE_VAL}) {
    EXPECT_THROW(CheckAtLeast("O", "f", v, 0), Error) << v;
    EXPECT_THROW(CheckPositive("O", "f", v), Error) << v;
    EXPECT_THROW(CheckInRange("O", "f", v, -1e300, 1e300), Error) << v;
    EXPECT_THROW(CheckFinite("O", "f", v), Error) << v;
  }
  EXPECT_THROW(CheckOption(false, "O", "f", "anything", 0), Error);
}

TEST(Files, AtomicWriteReplacesAndLeavesNoTemporary) {
  testing::TempDir dir;
  const auto file = dir / "a.txt";
  WriteFileAtomic(file, "one");
  WriteFileAtomic(file, "two");
  EXPECT_EQ(ReadFile(file), "two");
  EXPECT_EQ(std::distance(fs::directory_iterator(dir.path()), fs::directory_iterator()), 1);
}

TEST(Files, FailedWriteKeepsTheOldFile) {
  testing::TempDir dir;
  const auto file = dir / "a.txt";
  WriteFileAtomic(file, "old");
  EXPECT_THROW(WriteAtomic(file, [](const fs::path&) { throw Error("boom"); }), Error);
  EXPECT_EQ(ReadFile(file), "old");
  EXPECT_EQ(std::distance(fs::directory_iterator(dir.path()), fs::directory_iterator()), 1);
}

// The exchanging variant replaces the file, leaves no temporary behind, and a reader that
// opened the old file keeps reading the old contents.
TEST(Files, UnsyncedAtomicWriteReplacesAndKeepsOpenReadersOnTheOldFile) {
  testing::TempDir dir;
  const auto file = dir / "index.bin";
  const auto write = [&](const std::string& text) {
    WriteAtomicUnsynced(file, [&](const fs::path& tmp) { WriteFileAtomic(tmp, text); });
  };
  write("first");
  std::ifstream reader(file);
  write("second");
  EXPECT_EQ(ReadFile(file), "second");
  std::string old;
  reader >> old;
  EXPECT_EQ(old, "first");
  EXPECT_THROW(WriteAtomicUnsynced(file, [](const fs::path&) { throw Error("boom"); }), Error);
  EXPECT_EQ(ReadFile(file), "second");
  EXPECT_EQ(std::distance(fs::directory_iterator(dir.path()), fs::directory_iterator()), 1);
}

// kill -9 during a ReplaceDirectory leaves its temporary folder; the next one for the same
// folder removes those of this machine's dead processes, not a live one's, not another
// machine's (a cluster sharing the folder).
TEST(Files, ReplaceDirectoryRemovesTemporariesOfDeadProcesses) {
  testing::TempDir dir;
  pid_t dead = 4000000;
  while (dead > 1000 && !(::kill(dead, 0) != 0 && errno == ESRCH)) --dead;
  char host[256] = {};
  gethostname(host, sizeof(host) - 1);
  std::string tag;
  for (const char* c = host; *c; ++c)
    if (std::isalnum(static_cast<unsigned char>(*c)) || *c == '-') tag += *c;
  const fs::path stale = dir / (".obj.tmp-" + tag + "-" + std::to_string(dead) + "-0");
  const fs::path live = dir / (".obj.tmp-" + tag + "-1-0");  // init is alive
  const fs::path other = dir / (".obj.tmp-elsewhere-" + std::to_string(dead) + "-0");
  // A killed process not yet reaped by its parent (a re-run started right after the kill).
  const pid_t child = fork();
  if (child == 0) _exit(0);
  ASSERT_GT(child, 0);
  for (int i = 0; i < 1000; ++i) {
    std::string stat;
    std::getline(std::ifstream("/proc/" + std::to_string(child) + "/stat"), stat);
    if (stat.find(") Z") != std::string::npos) break;
    usleep(1000);
  }
  const fs::path zombie = dir / (".obj.tmp-" + tag + "-" + std::to_string(child) + "-0");
  for (const fs::path& p : {stale, live, other, zombie}) {
    fs::create_directories(p);
    WriteFileAtomic(p / "x", "partial");
  }
  ReplaceDirectory(dir / "obj", [](const fs::path& tmp) { WriteFileAtomic(tmp / "x", "1"); });
  waitpid(child, nullptr, 0);
  EXPECT_EQ(ReadFile(dir / "obj" / "x"), "1");
  EXPECT_FALSE(fs::exists(stale));
  EXPECT_FALSE(fs::exists(zombie));
  EXPECT_TRUE(fs::exists(live));
  EXPECT_TRUE(fs::exists(other));
}

TEST(Files, ReplaceDirectoryIsAllOrNothing) {
  testing::TempDir dir;
  const auto out = dir / "obj";
  ReplaceDirectory(out, [](const fs::path& tmp) { WriteFileAtomic(tmp / "x", "1"); });
  EXPECT_THROW(ReplaceDirectory(out,
                                [](const fs::path& tmp) {
                                  WriteFileAtomic(tmp / "x", "2");
                                  throw Error("half way");
                                }),
               Error);
  EXPECT_EQ(ReadFile(out / "x"), "1");
  ReplaceDirectory(out, [](const fs::path& tmp) { WriteFileAtomic(tmp / "y", "3"); });
  EXPECT_FALSE(fs::exists(out / "x"));
  EXPECT_EQ(ReadFile(out / "y"), "3");
  EXPECT_EQ(std::distance(fs::directory_iterator(dir.path()), fs::directory_iterator()), 1);
}

TEST(Files, FolderNameIgnoresTrailingSlash) {
  EXPECT_EQ(FolderName("a/b/"), "b");
  EXPECT_EQ(FolderName("a/b"), "b");
}

TEST(Json, SyntaxErrorNamesFileLineAndColumn) {
  testing::TempDir dir;
  WriteFileAtomic(dir / "bad.json", "{\n  \"a\": 1,\n  \"b\": ]\n}\n");
  testing::ExpectError([&] { ReadJsonFile(dir / "bad.json"); }, "bad.json: line 3");
}

// 100 000 nested '[' in a hypotheses or template file overflowed the stack in nlohmann::json's
// recursive dump (an error message) and copy (a template's extra): refused while parsing.
TEST(Json, NestingDeeperThanAHundredLevelsIsRefused) {
  EXPECT_NO_THROW(ParseJson(std::string(100, '[') + std::string(100, ']'), "ok.json"));
  try {
    ParseJson("{\"a\": " + std::string(100000, '[') + std::string(100000, ']') + "}", "deep.json");
    FAIL() << "accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("deep.json: invalid JSON: nested deeper than 100 levels"),
              std::string::npos)
        << e.what();
  }
}

// Counts and ids are range-checked before the cast: 1e11 passed RequireNumber and did not fit
// an int.
TEST(Json, IntegersAreCheckedBeforeTheyAreCast) {
  EXPECT_EQ(RequireInteger(Json(7), "f", "n", 0, 10), 7);
  EXPECT_EQ(RequireInteger(Json(7.0), "f", "n", 0, 10), 7);
  EXPECT_EQ(RequireInteger(Json(-3), "f", "n", -5, 10), -3);
  for (const Json& bad : {Json(7.5), Json(11), Json(-1), Json(1e11), Json("3"),
                          Json(std::numeric_limits<uint64_t>::max())})
    testing::ExpectError([&] { RequireInteger(bad, "f.json", "n", 0, 10); },
                         "f.json: n: expected an integer in 0..10");
}

TEST(Json, ObjectNamesAreLowercaseWordsOnly) {
  for (const char* good : {"poster", "box-2", "my_object", "7"})
    EXPECT_EQ(RequireObjectName(Json(good), "f.json", "name"), good);
  for (const char* bad : {"Poster", "a b", "", "x/y", "caf\xc3\xa9"}) {
    try {
      RequireObjectName(Json(bad), "f.json", "objects[0].name");
      ADD_FAILURE() << bad;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("f.json: objects[0].name: expected [a-z0-9_-]+"),
                std::string::npos)
          << e.what();
    }
  }
  EXPECT_THROW(RequireObjectName(Json(3), "f.json", "name"), Error);
}

// Against values worked by hand: a monotone map gives 1, a reversed one -1, and ties take
// their mean rank (a = 1 2 2 3 -> ranks 0 1.5 1.5 3; b = 1 3 2 4 -> 0 2 1 3: rho = 0.9487).
TEST(Statistics, QuantileIsTheElementAtItsRankRoundedDown) {
  const std::vector<double> v = {5, 1, 4, 2, 3, 10, 9, 8, 7, 6};
  EXPECT_EQ(Quantile(v, 0), 1);
  EXPECT_EQ(Quantile(v, 1), 10);
  EXPECT_EQ(Quantile(v, 0.9), 9);   // floor(0.9 x 9) = 8: the ninth smallest
  EXPECT_EQ(Quantile(v, 0.5), 5);   // floor(4.5) = 4
  EXPECT_EQ(Quantile(v, 2.0), 10);  // clamped
  EXPECT_EQ(Quantile({}, 0.5), 0);
}

TEST(Statistics, SpearmanCorrelation) {
  EXPECT_DOUBLE_EQ(SpearmanCorrelation({1, 2, 3, 4}, {10, 100, 1000, 1e4}), 1.0);
  EXPECT_DOUBLE_EQ(SpearmanCorrelation({1, 2, 3, 4}, {4, 3, 2, 1}), -1.0);
  EXPECT_NEAR(SpearmanCorrelation({1, 2, 2, 3}, {1, 3, 2, 4}), 4.5 / std::sqrt(4.5 * 5), 1e-12);
  EXPECT_EQ(SpearmanCorrelation({1, 1, 1}, {1, 2, 3}), 0.0);
  EXPECT_EQ(SpearmanCorrelation({1}, {2}), 0.0);
}

}  // namespace
}  // namespace defrecon
