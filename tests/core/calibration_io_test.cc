#include "server/core/calibration_io.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/core.hpp>

#include "tests/support/test_env.h"

namespace kerf {
namespace {

namespace fs = std::filesystem;

std::string WriteText(const std::string& name, const std::string& text) {
  const fs::path path = testing::TempDir() / name;
  std::ofstream(path) << text;
  return path.string();
}

// A valid pinhole file in TSLAM's layout; tests break one field at a time.
std::string GoodFile(
    const std::string& width = "640",
    const std::string& K =
        "rows: 3\n   cols: 3\n   dt: d\n   data: [ 500., 0., 320., 0., 501., 240., "
        "0., 0., 1. ]",
    const std::string& D =
        "rows: 1\n   cols: 5\n   dt: d\n   data: [ -0.1, 0.01, 0.001, -0.002, 0.0 ]",
    const std::string& extra = "") {
  return "%YAML:1.0\n---\nimage_width: " + width + "\nimage_height: 480\n" +
         "camera_matrix: !!opencv-matrix\n   " + K + "\n" +
         "distortion_coefficients: !!opencv-matrix\n   " + D + "\n" + extra;
}

// Expects the read to fail with a message naming the file and `field`.
void ExpectError(const std::string& path, const std::string& field) {
  Camera camera;
  const Status status = ReadCalibration(path, &camera);
  ASSERT_FALSE(status.ok()) << path;
  EXPECT_NE(status.message().find(path), std::string::npos) << status.message();
  EXPECT_NE(status.message().find(field), std::string::npos)
      << "expected '" << field << "' in: " << status.message();
}

TEST(CalibrationIo, LoadsTslamRunCamFile) {
  Camera camera;
  const std::string path = (testing::SharedDataDir() / "tslam-calib-runcam-1280x720.yml").string();
  const Status status = ReadCalibration(path, &camera);
  ASSERT_TRUE(status.ok()) << status.message();
  EXPECT_EQ(camera.model, CameraModelType::kPinholeRadTan);
  EXPECT_EQ(camera.width, 1280);
  EXPECT_EQ(camera.height, 720);
  EXPECT_EQ(camera.num_distortion, 5);
  EXPECT_DOUBLE_EQ(camera.fx(), 5.6179718862595769e+02);
  EXPECT_DOUBLE_EQ(camera.fy(), 5.6146049053435411e+02);
  EXPECT_DOUBLE_EQ(camera.cx(), 6.4349424059711373e+02);
  EXPECT_DOUBLE_EQ(camera.cy(), 3.4430617832682464e+02);
  EXPECT_DOUBLE_EQ(camera.params[4], -2.4776321654659408e-01);
  EXPECT_DOUBLE_EQ(camera.params[8], -1.0510058960990047e-02);
}

TEST(CalibrationIo, LoadsTslamExampleFileWithFloatsAndNoSpaceAfterColon) {
  Camera camera;
  const std::string path = (testing::SharedDataDir() / "tslam-calib-example-640x480.yml").string();
  const Status status = ReadCalibration(path, &camera);
  ASSERT_TRUE(status.ok()) << status.message();
  EXPECT_EQ(camera.width, 640);
  EXPECT_EQ(camera.height, 480);
  // Stored as 32-bit floats in the file.
  EXPECT_NEAR(camera.fx(), 926.695, 1e-4);
  EXPECT_NEAR(camera.fy(), 930.518, 1e-4);
  EXPECT_NEAR(camera.params[8], -3.82053, 1e-5);
}

class RoundTripTest : public ::testing::TestWithParam<Camera> {};

TEST_P(RoundTripTest, WriteThenReadIsExactAndOpenCVReadsIt) {
  const Camera& camera = GetParam();
  const std::string path = (testing::TempDir() / "calib.yml").string();
  ASSERT_TRUE(WriteCalibration(path, camera).ok());
  Camera back;
  const Status status = ReadCalibration(path, &back);
  ASSERT_TRUE(status.ok()) << status.message();
  EXPECT_EQ(back.model, camera.model);
  EXPECT_EQ(back.width, camera.width);
  EXPECT_EQ(back.height, camera.height);
  EXPECT_EQ(back.num_distortion, camera.num_distortion);
  EXPECT_EQ(back.params, camera.params);  // full double precision

  // OpenCV itself reads what we wrote.
  cv::FileStorage fs(path, cv::FileStorage::READ);
  ASSERT_TRUE(fs.isOpened());
  cv::Mat K, D;
  fs["camera_matrix"] >> K;
  fs["distortion_coefficients"] >> D;
  EXPECT_EQ(static_cast<int>(fs["image_width"]), camera.width);
  EXPECT_EQ(K.at<double>(0, 0), camera.fx());
  EXPECT_EQ(K.at<double>(1, 2), camera.cy());
  EXPECT_EQ(static_cast<int>(D.total()), camera.num_distortion);
  EXPECT_EQ(static_cast<std::string>(fs["distortion_model"]), ToString(camera.model));

  // Nothing but the file is left behind.
  int entries = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(testing::TempDir())) ++entries;
  EXPECT_EQ(entries, 1);
}

INSTANTIATE_TEST_SUITE_P(
    Models, RoundTripTest,
    ::testing::Values(Camera::Pinhole(640, 480, 500.123456789, 501, 320.5, 239.5,
                                      {-0.1, 0.02, 1e-4, -2e-4}),
                      Camera::Pinhole(1280, 720, 561.79718862595769, 561.46, 643.49, 344.3,
                                      {-0.24776321654659408, 0.0746, 2e-4, 2.3e-4, -0.0105}),
                      Camera::Pinhole(1920, 1080, 1000, 1000, 960, 540,
                                      {0.8, -0.1, 5e-4, -3e-4, 0.02, 1.1, 0.05, 0.01}),
                      Camera::Fisheye(1280, 720, 510, 510, 640, 360, {0.02, -0.01, 0.002, -2e-4})));

TEST(CalibrationIo, OverwritesAnExistingFile) {
  const std::string path = WriteText("calib.yml", "old contents");
  ASSERT_TRUE(WriteCalibration(path, Camera::Pinhole(64, 48, 50, 50, 32, 24)).ok());
  Camera back;
  ASSERT_TRUE(ReadCalibration(path, &back).ok());
  EXPECT_EQ(back.width, 64);
}

TEST(CalibrationIo, ReadsFisheyeModelAndHeaderlessYaml) {
  const std::string text =
      "image_width: 1280\nimage_height: 720\ndistortion_model: fisheye\n"
      "camera_matrix: !!opencv-matrix\n  rows: 3\n  cols: 3\n  dt: d\n"
      "  data: [400, 0, 640, 0, 400, 360, 0, 0, 1]\n"
      "distortion_coefficients: !!opencv-matrix\n  rows: 4\n  cols: 1\n  dt: d\n"
      "  data: [0.01, -0.002, 0.0003, -0.00004]\n";
  Camera camera;
  const Status status = ReadCalibration(WriteText("fisheye.yaml", text), &camera);
  ASSERT_TRUE(status.ok()) << status.message();
  EXPECT_EQ(camera.model, CameraModelType::kFisheye);
  EXPECT_DOUBLE_EQ(camera.params[7], -0.00004);
}

TEST(CalibrationIo, WritingAnInvalidCameraFails) {
  const std::string path = (testing::TempDir() / "bad.yml").string();
  const Status status = WriteCalibration(path, Camera::Pinhole(640, 480, -5, 500, 320, 240));
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find("fx"), std::string::npos) << status.message();
  EXPECT_FALSE(fs::exists(path));
}

TEST(CalibrationIo, WritingIntoAMissingFolderNamesThePath) {
  const std::string path = (testing::TempDir() / "no" / "such" / "calib.yml").string();
  const Status status = WriteCalibration(path, Camera::Pinhole(640, 480, 500, 500, 320, 240));
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find(path), std::string::npos) << status.message();
}

TEST(CalibrationIoErrors, GoodFileIsGood) {
  Camera camera;
  const Status status = ReadCalibration(WriteText("good.yml", GoodFile()), &camera);
  ASSERT_TRUE(status.ok()) << status.message();
}

TEST(CalibrationIoErrors, MissingKeys) {
  for (const std::string key :
       {"image_width", "image_height", "camera_matrix", "distortion_coefficients"}) {
    std::string text = GoodFile();
    // Rename the key so it is missing but the YAML stays valid.
    text.replace(text.find(key + ":"), key.size(), "x_" + key);
    ExpectError(WriteText("missing_" + key + ".yml", text), "missing key " + key);
  }
}

TEST(CalibrationIoErrors, WrongMatrixSizes) {
  ExpectError(WriteText("k23.yml", GoodFile("640",
                                            "rows: 2\n   cols: 3\n   dt: d\n   data: [ 500., 0., "
                                            "320., 0., 501., 240. ]")),
              "camera_matrix must be 3x3, got 2x3");
  ExpectError(
      WriteText("d3.yml", GoodFile("640",
                                   "rows: 3\n   cols: 3\n   dt: d\n   data: [ 500., 0., "
                                   "320., 0., 501., 240., 0., 0., 1. ]",
                                   "rows: 1\n   cols: 3\n   dt: d\n   data: [ 0.1, 0.2, 0.3 ]")),
      "distortion_coefficients");
  ExpectError(WriteText("d22.yml",
                        GoodFile("640",
                                 "rows: 3\n   cols: 3\n   dt: d\n   data: [ 500., 0., 320., 0., "
                                 "501., 240., 0., 0., 1. ]",
                                 "rows: 2\n   cols: 2\n   dt: d\n   data: [ 0.1, 0.2, 0.3, 0.4 ]")),
              "distortion_coefficients must be 1xN or Nx1");
  ExpectError(WriteText("d12.yml", GoodFile("640",
                                            "rows: 3\n   cols: 3\n   dt: d\n   data: [ 500., 0., "
                                            "320., 0., 501., 240., 0., 0., 1. ]",
                                            "rows: 1\n   cols: 12\n   dt: d\n   data: [ 0, 0, 0, "
                                            "0, 0, 0, 0, 0, 0, 0, 0, 0 ]")),
              "4, 5 or 8, got 12");
  ExpectError(WriteText("fisheye5.yml", GoodFile("640",
                                                 "rows: 3\n   cols: 3\n   dt: d\n   data: [ 500., "
                                                 "0., 320., 0., 501., 240., 0., 0., 1. ]",
                                                 "rows: 1\n   cols: 5\n   dt: d\n   data: [ 0, 0, "
                                                 "0, 0, 0 ]",
                                                 "distortion_model: fisheye\n")),
              "fisheye model needs 4, got 5");
  // rows x cols disagreeing with the data count.
  ExpectError(WriteText("short.yml", GoodFile("640",
                                              "rows: 3\n   cols: 3\n   dt: d\n   data: [ 500., 0., "
                                              "320. ]")),
              "camera_matrix declares 3x3 but has 3 values");
}

TEST(CalibrationIoErrors, NonFiniteValues) {
  ExpectError(WriteText("nan.yml", GoodFile("640",
                                            "rows: 3\n   cols: 3\n   dt: d\n   data: [ .nan, 0., "
                                            "320., 0., 501., 240., 0., 0., 1. ]")),
              "camera_matrix");
  ExpectError(
      WriteText("inf.yml", GoodFile("640",
                                    "rows: 3\n   cols: 3\n   dt: d\n   data: [ 500., 0., 320., 0., "
                                    "501., 240., 0., 0., 1. ]",
                                    "rows: 1\n   cols: 4\n   dt: d\n   data: [ 0.1, .inf, 0, 0 ]")),
      "distortion_coefficients(0,1) is not finite");
}

TEST(CalibrationIoErrors, BadFocalLengthSkewAndLastRow) {
  ExpectError(WriteText("neg_fx.yml", GoodFile("640",
                                               "rows: 3\n   cols: 3\n   dt: d\n   data: [ -500., "
                                               "0., 320., 0., 501., 240., 0., 0., 1. ]")),
              "(fx) must be positive");
  ExpectError(WriteText("zero_fy.yml", GoodFile("640",
                                                "rows: 3\n   cols: 3\n   dt: d\n   data: [ 500., "
                                                "0., 320., 0., 0., 240., 0., 0., 1. ]")),
              "(fy) must be positive");
  ExpectError(WriteText("skew.yml", GoodFile("640",
                                             "rows: 3\n   cols: 3\n   dt: d\n   data: [ 500., 2., "
                                             "320., 0., 501., 240., 0., 0., 1. ]")),
              "skew");
  ExpectError(WriteText("row3.yml", GoodFile("640",
                                             "rows: 3\n   cols: 3\n   dt: d\n   data: [ 500., 0., "
                                             "320., 0., 501., 240., 0., 0., 2. ]")),
              "camera_matrix must be");
}

TEST(CalibrationIoErrors, BadImageSizeAndModel) {
  ExpectError(WriteText("w_neg.yml", GoodFile("-640")), "image_width must be positive");
  ExpectError(WriteText("w_frac.yml", GoodFile("640.5")), "image_width must be a whole number");
  ExpectError(WriteText("w_text.yml", GoodFile("wide")), "image_width must be a number");
  ExpectError(WriteText("model.yml", GoodFile("640",
                                              "rows: 3\n   cols: 3\n   dt: d\n   data: [ 500., 0., "
                                              "320., 0., 501., 240., 0., 0., 1. ]",
                                              "rows: 1\n   cols: 4\n   dt: d\n   data: [ 0, 0, 0, "
                                              "0 ]",
                                              "distortion_model: omnidirectional\n")),
              "distortion_model 'omnidirectional' is not supported");
  ExpectError(WriteText("k_scalar.yml",
                        "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\ncamera_matrix: 5\n"),
              "camera_matrix must be an !!opencv-matrix");
}

TEST(CalibrationIoErrors, UnreadableOrNotYaml) {
  ExpectError((testing::TempDir() / "does_not_exist.yml").string(), "cannot open");
  ExpectError(testing::TempDir().string(), "folder");
  ExpectError(WriteText("empty.yml", ""), "empty");
  ExpectError(WriteText("binary.yml", std::string("\x7f"
                                                  "ELF\x02\x01\x01\0\0\0",
                                                  10)),
              "binary");
  ExpectError(WriteText("broken.yml", "%YAML:1.0\n---\nimage_width: [1, 2\n"), "not a valid");
  ExpectError(WriteText("text.yml", "just some words, no colon here\n"), "");
}

TEST(CalibrationIoErrors, InputsThatHangOrCrashOpenCVsParserAreErrors) {
  // Found by fuzzing: cv::FileStorage never returns on the first and throws
  // std::length_error on the second. Kerf's reader says what is wrong.
  ExpectError(WriteText("hang.yml", "%YAML:1.\n---i:1\nima-\n "), "line 2: unexpected text");
  ExpectError(
      WriteText("length.yml", GoodFile("640", "rows: 3\n   : >3\n   dt: d\n   data: [ 1 ]")),
      "line 7: expected 'key: value'");
  ExpectError(WriteText("tab.yml", "image_width: 640\n\trows: 3\n"), "tabs");
  ExpectError(WriteText("unterminated.yml",
                        GoodFile("640", "rows: 3\n   cols: 3\n   dt: d\n   data: [ 1, 2")),
              "unterminated '['");
  ExpectError(WriteText("twodocs.yml", "---\nimage_width: 640\n---\nimage_width: 320\n"),
              "more than one YAML document");
  ExpectError(WriteText("dup.yml", GoodFile() + "image_width: 320\n"), "duplicate key image_width");
  ExpectError(WriteText("xml.yml", "<?xml version=\"1.0\"?>\n<opencv_storage/>\n"), "XML");
  ExpectError(WriteText("word.yml", GoodFile("640",
                                             "rows: 3\n   cols: 3\n   dt: d\n   data: [ 500., 0., "
                                             "320., 0., abc, 240., 0., 0., 1. ]")),
              "camera_matrix(1,1) 'abc' is not a number");
}

TEST(CalibrationIo, CommentsExtraKeysAndNestedValuesAreSkipped) {
  const std::string text = "%YAML:1.0\n---\n# written by hand\ncalibration_time: \"today\"\n" +
                           std::string("extra:\n  nested: [1,\n 2]\n  more: {a: 1}\n") +
                           GoodFile().substr(std::string("%YAML:1.0\n---\n").size()) +
                           "avg_reprojection_error: 0.12  # px\n";
  Camera camera;
  const Status status = ReadCalibration(WriteText("extra.yml", text), &camera);
  ASSERT_TRUE(status.ok()) << status.message();
  EXPECT_DOUBLE_EQ(camera.fy(), 501.0);
}

}  // namespace
}  // namespace kerf
