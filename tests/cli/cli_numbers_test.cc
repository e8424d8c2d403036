// Numeric command-line arguments are checked for meaning, not only syntax
// (issue #13): CLI::PositiveNumber let nan and inf through, so `kerf track
// --max-rms-px nan` reported every frame lost without saying why and `kerf
// detect --marker-size inf` printed infinite poses. Each is now refused
// before any work, naming the option.
#include <gtest/gtest.h>

#include <fstream>

#include "tests/service/process_util.h"
#include "tests/support/test_env.h"

namespace kerf {
namespace {

TEST(CliNumbers, NanAndInfAreRefusedNamingTheOption) {
  const auto dir = testing::TempDir();
  std::ofstream(dir / "x.png") << "x";
  const std::string in = dir.string();
  const std::vector<std::vector<std::string>> cases = {
      {"track", "--map", "m.kmap", "--input", in, "--calib", "c.yml", "-o", "p.tum", "--max-rms-px",
       "nan"},
      {"track", "--map", "m.kmap", "--input", in, "--calib", "c.yml", "-o", "p.tum", "--inlier-px",
       "inf"},
      {"track", "--map", "m.kmap", "--input", in, "--calib", "c.yml", "-o", "p.tum", "--max-frames",
       "-5"},
      {"detect", "--family", "stag-hd11", "--marker-size", "inf", (dir / "x.png").string()},
      {"detect", "--family", "stag-hd11", "--marker-size", "nan", (dir / "x.png").string()},
      {"map", "--input", in, "--calib", "c.yml", "-o", "m.kmap", "--tag-size", "nan"},
      {"map", "--input", in, "--calib", "c.yml", "-o", "m.kmap", "--tau-m", "inf"},
      {"map", "import", (dir / "x.png").string(), "--tag-size", "nan", "-o", "m.kmap"},
  };
  for (std::vector<std::string> args : cases) {
    size_t value = 1;
    while (args[value] != "nan" && args[value] != "inf" && args[value] != "-5") ++value;
    const std::string option = args[value - 1];
    SCOPED_TRACE(option);
    args.insert(args.begin(), (testing::BinaryDir() / "tools/kerf/kerf").string());
    const std::string log = (dir / "kerf.log").string();
    testing::ChildProcess kerf;
    ASSERT_TRUE(kerf.Start(args, {}, log));
    const std::optional<int> exit = kerf.Wait(30.0);
    ASSERT_TRUE(exit.has_value());
    EXPECT_NE(*exit, 0);
    EXPECT_LT(*exit, 128);
    std::ifstream f(log);
    const std::string text((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    EXPECT_NE(text.find(option), std::string::npos) << text;
  }
}

}  // namespace
}  // namespace kerf
