// Image decoding behind the header size check (server/core/image_decode.h):
// every format's header is read right on real encoder output, absurd claimed
// sizes are refused before decoding (the 68-byte PNG claiming 60000x60000
// aborted kerf detect/track/map/calibrate and kerfd, issue #13), and bad
// files in an image folder are skipped one by one, never ending the folder.
#include "server/core/image_decode.h"

#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "server/core/atomic_file.h"
#include "server/core/image_source.h"
#include "tests/support/test_env.h"

namespace kerf {
namespace {

std::string Encode(const std::string& ext, const cv::Mat& image) {
  std::vector<uchar> bytes;
  EXPECT_TRUE(cv::imencode(ext, image, bytes)) << ext;
  return std::string(bytes.begin(), bytes.end());
}

cv::Mat TestImage(int width, int height) {
  cv::Mat image(height, width, CV_8UC3);
  cv::randu(image, 0, 255);
  cv::GaussianBlur(image, image, cv::Size(5, 5), 0);
  return image;
}

std::string Regression(const std::string& name) {
  std::string bytes;
  EXPECT_TRUE(
      ReadFileToString((testing::SourceDir() / "tests/fuzz/corpus/image" / name).string(), &bytes)
          .ok());
  return bytes;
}

TEST(ImageDecode, HeadersOfEveryFormatGiveTheEncodedSize) {
  const cv::Mat image = TestImage(77, 41);
  for (const char* ext : {".png", ".jpg", ".bmp", ".tiff", ".ppm", ".pgm", ".webp"}) {
    SCOPED_TRACE(ext);
    cv::Mat grey;
    cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
    const std::string bytes = Encode(ext, std::string(ext) == ".pgm" ? grey : image);
    ImageHeader header;
    ASSERT_TRUE(ReadImageHeader(bytes, &header).ok());
    EXPECT_EQ(header.width, 77);
    EXPECT_EQ(header.height, 41);
    cv::Mat decoded;
    ASSERT_TRUE(DecodeImage(bytes, ext, cv::IMREAD_COLOR, &decoded).ok());
    EXPECT_EQ(decoded.size(), image.size());
    ASSERT_TRUE(DecodeImage(bytes, ext, cv::IMREAD_GRAYSCALE, &decoded).ok());
    EXPECT_EQ(decoded.type(), CV_8UC1);
  }
  // Lossy WebP has its own header layout (OpenCV's default is lossless).
  std::vector<uchar> lossy;
  ASSERT_TRUE(cv::imencode(".webp", image, lossy, {cv::IMWRITE_WEBP_QUALITY, 90}));
  ImageHeader header;
  ASSERT_TRUE(ReadImageHeader(std::string(lossy.begin(), lossy.end()), &header).ok());
  EXPECT_EQ(header.width, 77);
  EXPECT_EQ(header.height, 41);
}

TEST(ImageDecode, ThePngThatAbortedKerfdIsRefusedByItsHeader) {
  const std::string png = Regression("regression-png-60000x60000.png");
  ASSERT_LT(png.size(), 120u);
  ImageHeader header;
  ASSERT_TRUE(ReadImageHeader(png, &header).ok());
  EXPECT_EQ(header.width, 60000);
  cv::Mat image;
  const Status s = DecodeImage(png, "bomb.png", cv::IMREAD_COLOR, &image);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("bomb.png"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("60000x60000"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("16384"), std::string::npos) << s.message();
  EXPECT_TRUE(image.empty());
  const Status jpeg = DecodeImage(Regression("regression-jpeg-60000x60000.jpg"), "bomb.jpg",
                                  cv::IMREAD_COLOR, &image);
  ASSERT_FALSE(jpeg.ok());
  EXPECT_NE(jpeg.message().find("JPEG header claims 60000x60000"), std::string::npos)
      << jpeg.message();
}

TEST(ImageDecode, ClaimedSizesAreCheckedPerFormatBeforeDecoding) {
  const cv::Mat image = TestImage(64, 48);
  // Patch each format's size field to claim 30000 x 30000 (900 MP).
  std::string bmp = Encode(".bmp", image);
  const int32_t big = 30000;
  std::memcpy(&bmp[18], &big, 4);
  std::memcpy(&bmp[22], &big, 4);
  std::string pgm = "P5\n# a comment\n30000 30000\n255\n" + std::string(100, '\0');
  std::vector<uchar> lossy;  // VP8 (quality < 100): 14-bit sizes at 26 and 28
  ASSERT_TRUE(cv::imencode(".webp", image, lossy, {cv::IMWRITE_WEBP_QUALITY, 90}));
  std::string webp(lossy.begin(), lossy.end());
  ASSERT_EQ(webp.substr(12, 4), "VP8 ");
  webp[26] = static_cast<char>(0xFF);
  webp[27] = 0x3F;
  webp[28] = static_cast<char>(0xFF);
  webp[29] = 0x3F;
  // 10000 x 8000 = 80 MP: each side within 16384 but more pixels than the limit.
  std::string png = Encode(".png", image);
  png[18] = static_cast<char>(10000 >> 8);
  png[19] = static_cast<char>(10000 & 0xFF);
  png[22] = static_cast<char>(8000 >> 8);
  png[23] = static_cast<char>(8000 & 0xFF);
  for (const auto& [name, bytes] : std::vector<std::pair<std::string, std::string>>{
           {"bmp", bmp}, {"pgm", pgm}, {"webp", webp}, {"png", png}}) {
    SCOPED_TRACE(name);
    cv::Mat out;
    const Status s = DecodeImage(bytes, name, cv::IMREAD_COLOR, &out);
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.message().find("claims"), std::string::npos) << s.message();
    EXPECT_TRUE(out.empty());
  }
  // A smaller limit applies too.
  ImageLimits tight;
  tight.max_side = 32;
  cv::Mat out;
  EXPECT_FALSE(DecodeImage(Encode(".png", image), "x", cv::IMREAD_COLOR, &out, tight).ok());
}

TEST(ImageDecode, EmptyTruncatedAndForeignFilesAreErrorsNamingTheFile) {
  const auto dir = testing::TempDir();
  const std::string empty = (dir / "empty.png").string();
  std::ofstream(empty).close();
  cv::Mat out;
  Status s = ReadImageFile(empty, cv::IMREAD_COLOR, &out);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("empty.png: empty file"), std::string::npos) << s.message();
  s = ReadImageFile((dir / "missing.png").string(), cv::IMREAD_COLOR, &out);
  EXPECT_NE(s.message().find("missing.png"), std::string::npos) << s.message();

  const std::string png = Encode(".png", TestImage(64, 48));
  s = DecodeImage(png.substr(0, 40), "cut.png", cv::IMREAD_COLOR, &out);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("cut.png"), std::string::npos) << s.message();
  s = DecodeImage(png.substr(0, 20), "cut.png", cv::IMREAD_COLOR, &out);
  EXPECT_NE(s.message().find("truncated PNG header"), std::string::npos) << s.message();
  s = DecodeImage("#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n", "x.hdr", cv::IMREAD_COLOR, &out);
  EXPECT_NE(s.message().find("not an image Kerf reads"), std::string::npos) << s.message();
}

// A folder with a zero-byte frame and the crafted PNG among good frames:
// every good frame is delivered, each bad one is one skippable error naming
// its file (it used to end the folder, and kerfd restarted it from frame 0).
TEST(ImageDecode, BadFilesInAFolderAreSkippedOneByOne) {
  const auto dir = testing::TempDir() / "frames";
  std::filesystem::create_directories(dir);
  for (int i : {0, 1, 4, 5}) {
    char name[16];  // not "f" + std::to_string(i): GCC 12's -Wrestrict misfires on it
    std::snprintf(name, sizeof(name), "f%d.png", i);
    ASSERT_TRUE(cv::imwrite((dir / name).string(), TestImage(32, 24)));
  }
  std::ofstream(dir / "f2.png").close();
  std::filesystem::copy_file(
      testing::SourceDir() / "tests/fuzz/corpus/image/regression-png-60000x60000.png",
      dir / "f3.png");
  std::unique_ptr<ImageSource> source;
  ASSERT_TRUE(OpenImageSource(dir.string(), {}, &source).ok());
  std::vector<std::string> bad;
  std::vector<int64_t> good;
  while (true) {
    Frame frame;
    bool end = false;
    ASSERT_TRUE(NextGoodFrame(source.get(), &frame, &end, [&](const Status& s) {
                  bad.push_back(s.message());
                }).ok());
    if (end) break;
    good.push_back(frame.index);
  }
  EXPECT_EQ(good, (std::vector<int64_t>{0, 1, 4, 5}));
  ASSERT_EQ(bad.size(), 2u);
  EXPECT_NE(bad[0].find("f2.png: empty file"), std::string::npos) << bad[0];
  EXPECT_NE(bad[1].find("f3.png"), std::string::npos) << bad[1];
  EXPECT_NE(bad[1].find("60000x60000"), std::string::npos) << bad[1];

  // Preloading skips them the same way; without a callback the first is an error.
  std::vector<Frame> frames;
  ASSERT_TRUE(OpenImageSource(dir.string(), {}, &source).ok());
  int reported = 0;
  ASSERT_TRUE(ReadAllFrames(source.get(), &frames, 100, [&](const Status&) { ++reported; }).ok());
  EXPECT_EQ(frames.size(), 4u);
  EXPECT_EQ(reported, 2);
  ASSERT_TRUE(OpenImageSource(dir.string(), {}, &source).ok());
  EXPECT_FALSE(ReadAllFrames(source.get(), &frames).ok());
}

}  // namespace
}  // namespace kerf
