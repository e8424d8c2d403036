// Calibration files in every convention users have (calibration_io.h): the
// files below are written the way each tool writes them (TSLAM/UcoSLAM's
// ImageParams::saveToXMLFile, OpenCV's calibration sample, ROS
// camera_calibration, Kalibr), plus TSLAM's own files from ../shared/data.
// Every accepted file prints the model it was read as; keys that could
// change the model and are not understood are refused by name.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "server/core/calibration_io.h"
#include "tests/support/test_env.h"

namespace kerf {
namespace {

namespace fs = std::filesystem;

// Replaces the one occurrence of `from` (which must be there).
void Replace(std::string* text, const std::string& from, const std::string& to) {
  const size_t at = text->find(from);
  ASSERT_NE(at, std::string::npos) << from;
  text->replace(at, from.size(), to);
}

std::string WriteText(const std::string& name, const std::string& text) {
  const fs::path path = testing::TempDir() / name;
  std::ofstream(path) << text;
  return path.string();
}

struct Read {
  Status status;
  Camera camera;
  CalibrationSource source;
};

Read ReadText(const std::string& name, const std::string& text) {
  Read r;
  r.status = ReadCalibration(WriteText(name, text), &r.camera, &r.source);
  return r;
}

void ExpectRefused(const std::string& name, const std::string& text, const std::string& field) {
  const Read r = ReadText(name, text);
  ASSERT_FALSE(r.status.ok()) << name << " was accepted as "
                              << DescribeCalibration(r.camera, r.source);
  EXPECT_NE(r.status.message().find(name), std::string::npos) << r.status.message();
  EXPECT_NE(r.status.message().find(field), std::string::npos)
      << "expected '" << field << "' in: " << r.status.message();
}

// What TSLAM's ImageParams::saveToXMLFile writes for a fisheye camera: float
// matrices, the coefficients padded to 1x5, baseline and depth scale, and
// fisheye_model last.
const char* kTslamFisheye = R"(%YAML:1.0
---
image_width: 1280
image_height: 720
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: f
   data: [ 5.60125e+02, 0., 6.40250e+02, 0., 5.60500e+02, 3.59750e+02, 0.,
       0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: f
   data: [ 2.51000e-02, -1.18000e-02, 2.10000e-03, -3.00000e-04, 0. ]
baseline: -1.
rgb_depthscale: 1.
fisheye_model: 1
)";

TEST(CalibrationConventions, TslamFisheyeModelOneIsFisheye) {
  const Read r = ReadText("tslam_fisheye.yml", kTslamFisheye);
  ASSERT_TRUE(r.status.ok()) << r.status.message();
  EXPECT_EQ(r.camera.model, CameraModelType::kFisheye);
  EXPECT_EQ(r.camera.num_distortion, 4);
  EXPECT_FLOAT_EQ(r.camera.fx(), 560.125f);
  EXPECT_FLOAT_EQ(r.camera.params[4], 0.0251f);
  EXPECT_FLOAT_EQ(r.camera.params[7], -0.0003f);
  EXPECT_EQ(r.source.convention, "TSLAM fisheye_model: 1");
  const std::string line = DescribeCalibration(r.camera, r.source);
  EXPECT_EQ(line.rfind("camera: fisheye (Kannala-Brandt, 4 coefficients) 1280x720 from ", 0), 0u)
      << line;
  EXPECT_NE(line.find("(TSLAM fisheye_model: 1)"), std::string::npos) << line;
}

TEST(CalibrationConventions, TslamFisheyeWithARealFifthCoefficientIsRefused) {
  std::string text = kTslamFisheye;
  Replace(&text, "-3.00000e-04, 0. ]", "-3.00000e-04, 0.01 ]");
  ExpectRefused("tslam_fisheye5.yml", text, "fisheye model needs 4, got 5");
}

TEST(CalibrationConventions, FisheyeModelZeroAndTslamCapitalisedKeys) {
  // OpenCV's calibration sample (and UcoSLAM's older files) spell the keys
  // image_Width / Camera_Matrix / Distortion_Coefficients.
  const Read r = ReadText("tslam_caps.yml", R"(%YAML:1.0
---
calibration_time: "Mon Dec 21 10:00:00 2026"
nr_of_frames: 25
image_Width: 640
image_Height: 480
board_width: 9
board_height: 6
square_size: 25.
# flags: +fix_k4 +fix_k5
flags: 6144
fisheye_model: 0
Camera_Matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 5.2e+02, 0., 3.2e+02, 0., 5.2e+02, 2.4e+02, 0., 0., 1. ]
Distortion_Coefficients: !!opencv-matrix
   rows: 5
   cols: 1
   dt: d
   data: [ -0.21, 0.05, 1.e-04, -2.e-04, 0. ]
avg_reprojection_error: 0.31
per_view_reprojection_errors: !!opencv-matrix
   rows: 2
   cols: 1
   dt: f
   data: [ 0.3, 0.32 ]
image_points: !!opencv-matrix
   rows: 1
   cols: 2
   dt: "2f"
   data: [ 1., 2., 3., 4. ]
)");
  ASSERT_TRUE(r.status.ok()) << r.status.message();
  EXPECT_EQ(r.camera.model, CameraModelType::kPinholeRadTan);
  EXPECT_EQ(r.camera.width, 640);
  EXPECT_EQ(r.camera.num_distortion, 5);
  EXPECT_EQ(r.source.convention, "TSLAM fisheye_model: 0");
}

TEST(CalibrationConventions, OpenCvSampleFisheyeWithFourByOne) {
  const Read r = ReadText("opencv_sample_fisheye.yml", R"(%YAML:1.0
---
image_width: 1280
image_height: 720
flags: 14
fisheye_model: 1
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 4.1e+02, 0., 6.4e+02, 0., 4.1e+02, 3.6e+02, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 4
   cols: 1
   dt: d
   data: [ 0.02, -0.01, 0.002, -0.0002 ]
)");
  ASSERT_TRUE(r.status.ok()) << r.status.message();
  EXPECT_EQ(r.camera.model, CameraModelType::kFisheye);
}

TEST(CalibrationConventions, FisheyeModelContradictionsAndBadValuesAreRefused) {
  std::string text = kTslamFisheye;
  ExpectRefused("contradiction.yml", text + "distortion_model: plumb_bob\n",
                "distortion_model 'plumb_bob' contradicts fisheye_model: 1");
  text = kTslamFisheye;
  Replace(&text, "fisheye_model: 1", "fisheye_model: 2");
  ExpectRefused("fisheye2.yml", text, "fisheye_model");
  Replace(&text, "fisheye_model: 2", "fisheye_model: yes");
  ExpectRefused("fisheye_yes.yml", text, "fisheye_model");
}

TEST(CalibrationConventions, TslamSharedFilesStillLoadAsPinhole) {
  for (const char* name : {"tslam-calib-runcam-1280x720.yml", "tslam-calib-example-640x480.yml"}) {
    Camera camera;
    CalibrationSource source;
    const std::string path = (testing::SharedDataDir() / name).string();
    const Status s = ReadCalibration(path, &camera, &source);
    ASSERT_TRUE(s.ok()) << s.message();
    EXPECT_EQ(camera.model, CameraModelType::kPinholeRadTan);
    EXPECT_EQ(source.convention, "OpenCV");
    const std::string line = DescribeCalibration(camera, source);
    EXPECT_EQ(line.rfind("camera: pinhole (radial-tangential, 5 coefficients) ", 0), 0u) << line;
  }
  // The RunCam model folds in the image corners: loaded, and said.
  Camera camera;
  CalibrationSource source;
  ASSERT_TRUE(
      ReadCalibration((testing::SharedDataDir() / "tslam-calib-runcam-1280x720.yml").string(),
                      &camera, &source)
          .ok());
  ASSERT_EQ(source.notes.size(), 1u);
  EXPECT_NE(source.notes[0].find("beyond the lens model's fold"), std::string::npos);
  const double percent = std::stod(source.notes[0]);
  EXPECT_GT(percent, 3.0);
  EXPECT_LT(percent, 12.0);  // docs/core.md: about 7 %
}

// camera_calibration's ost.yaml (ROS 1 and 2), monocular.
const char* kRosPlumbBob = R"(image_width: 640
image_height: 480
camera_name: narrow_stereo
camera_matrix:
  rows: 3
  cols: 3
  data: [486.2, 0.0, 315.3, 0.0, 485.4, 245.9, 0.0, 0.0, 1.0]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.2, 0.05, 0.0006, -0.0008, 0.0]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
projection_matrix:
  rows: 3
  cols: 4
  data: [486.2, 0.0, 315.3, 0.0, 0.0, 485.4, 245.9, 0.0, 0.0, 0.0, 1.0, 0.0]
)";

TEST(CalibrationConventions, RosCameraInfoPlumbBob) {
  const Read r = ReadText("ost.yaml", kRosPlumbBob);
  ASSERT_TRUE(r.status.ok()) << r.status.message();
  EXPECT_EQ(r.camera.model, CameraModelType::kPinholeRadTan);
  EXPECT_DOUBLE_EQ(r.camera.fx(), 486.2);
  EXPECT_DOUBLE_EQ(r.camera.cy(), 245.9);
  EXPECT_DOUBLE_EQ(r.camera.params[4], -0.2);
  EXPECT_EQ(r.camera.num_distortion, 5);
  EXPECT_EQ(r.source.convention, "ROS camera_info 'narrow_stereo'");
  EXPECT_TRUE(r.source.notes.empty());
}

TEST(CalibrationConventions, RosCameraInfoEquidistantAndRational) {
  std::string text = kRosPlumbBob;
  Replace(&text, "plumb_bob", "equidistant");
  Replace(&text, "cols: 5\n  data: [-0.2, 0.05, 0.0006, -0.0008, 0.0]",
          "cols: 4\n  data: [0.01, -0.002, 0.0003, -0.00004]");
  Read r = ReadText("ost_equidistant.yaml", text);
  ASSERT_TRUE(r.status.ok()) << r.status.message();
  EXPECT_EQ(r.camera.model, CameraModelType::kFisheye);
  EXPECT_DOUBLE_EQ(r.camera.params[7], -0.00004);

  text = kRosPlumbBob;
  Replace(&text, "plumb_bob", "rational_polynomial");
  Replace(&text, "cols: 5\n  data: [-0.2, 0.05, 0.0006, -0.0008, 0.0]",
          "cols: 8\n  data: [0.8, -0.1, 5e-4, -3e-4, 0.02, 1.1, 0.05, 0.01]");
  r = ReadText("ost_rational.yaml", text);
  ASSERT_TRUE(r.status.ok()) << r.status.message();
  EXPECT_EQ(r.camera.num_distortion, 8);
  EXPECT_DOUBLE_EQ(r.camera.params[11], 0.01);
  EXPECT_NE(DescribeCalibration(r.camera, r.source).find("rational"), std::string::npos);
  // rational_polynomial with 5 coefficients is not what it says.
  text = kRosPlumbBob;
  Replace(&text, "plumb_bob", "rational_polynomial");
  ExpectRefused("ost_rational5.yaml", text, "rational_polynomial takes 8");
}

TEST(CalibrationConventions, RosRectifiedStereoCameraUsesTheRawModelAndSaysSo) {
  std::string text = kRosPlumbBob;
  Replace(&text, "data: [486.2, 0.0, 315.3, 0.0, 0.0, 485.4",
          "data: [400.0, 0.0, 320.0, -40.0, 0.0, 400.0");
  const Read r = ReadText("ost_right.yaml", text);
  ASSERT_TRUE(r.status.ok()) << r.status.message();
  EXPECT_DOUBLE_EQ(r.camera.fx(), 486.2);
  ASSERT_EQ(r.source.notes.size(), 1u);
  EXPECT_NE(r.source.notes[0].find("rectified"), std::string::npos);
}

TEST(CalibrationConventions, RosKeysThatWouldChangeTheModelAreRefused) {
  ExpectRefused("ost_binning.yaml", std::string(kRosPlumbBob) + "binning_x: 2\n", "binning_x");
  ExpectRefused("ost_roi.yaml",
                std::string(kRosPlumbBob) +
                    "roi:\n  x_offset: 10\n  y_offset: 0\n  height: 0\n  width: 0\n"
                    "  do_rectify: false\n",
                "roi.x_offset");
  std::string text = kRosPlumbBob;
  Replace(&text, "data: [1.0, 0.0, 0.0, 0.0, 1.0", "data: [2.0, 0.0, 0.0, 0.0, 1.0");
  ExpectRefused("ost_r.yaml", text, "rectification_matrix is not a rotation");
  text = kRosPlumbBob;
  Replace(&text, "plumb_bob", "fov");
  ExpectRefused("ost_fov.yaml", text, "distortion_model 'fov' is not supported");
  // A full-image roi is the same as none.
  const Read r = ReadText("ost_fullroi.yaml",
                          std::string(kRosPlumbBob) +
                              "binning_x: 1\nbinning_y: 0\nroi:\n  x_offset: 0\n  y_offset: 0\n"
                              "  height: 480\n  width: 640\n  do_rectify: false\n");
  EXPECT_TRUE(r.status.ok()) << r.status.message();
}

// Kalibr's camchain.yaml for a stereo rig (EuRoC-like numbers).
const char* kKalibrStereo = R"(cam0:
  T_cam_imu:
  - [0.0148655429818, -0.999880929698, 0.00414029679422, -0.0216401454975]
  - [0.999557249008, 0.0149672133247, 0.025715529948, -0.064676986768]
  - [-0.0257744366974, 0.00375618835797, 0.999660727178, 0.00981073058949]
  - [0.0, 0.0, 0.0, 1.0]
  cam_overlaps: [1]
  camera_model: pinhole
  distortion_coeffs: [-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05]
  distortion_model: radtan
  intrinsics: [458.654, 457.296, 367.215, 248.375]
  resolution: [752, 480]
  rostopic: /cam0/image_raw
  timeshift_cam_imu: 0.0
cam1:
  T_cn_cnm1:
  - [0.999997256477797, -0.002317135723275, -0.000343393120620, 0.110074137800478]
  - [0.002312067192432, 0.999898048507103, -0.014090668452683, -0.000156612054392]
  - [0.000376008102320, 0.014089835846691, 0.999900662638081, 0.000889382785432]
  - [0.0, 0.0, 0.0, 1.0]
  cam_overlaps: [0]
  camera_model: pinhole
  distortion_coeffs: [-0.28368365, 0.07451284, -0.00010473, -3.55590700e-05]
  distortion_model: radtan
  intrinsics: [457.587, 456.134, 379.999, 255.238]
  resolution: [752, 480]
  rostopic: /cam1/image_raw
)";

TEST(CalibrationConventions, KalibrRadtanCamchainReadsCam0) {
  const Read r = ReadText("camchain.yaml", kKalibrStereo);
  ASSERT_TRUE(r.status.ok()) << r.status.message();
  EXPECT_EQ(r.camera.model, CameraModelType::kPinholeRadTan);
  EXPECT_EQ(r.camera.width, 752);
  EXPECT_EQ(r.camera.height, 480);
  EXPECT_DOUBLE_EQ(r.camera.fx(), 458.654);
  EXPECT_DOUBLE_EQ(r.camera.fy(), 457.296);
  EXPECT_DOUBLE_EQ(r.camera.cx(), 367.215);
  EXPECT_DOUBLE_EQ(r.camera.params[4], -0.28340811);     // k1
  EXPECT_DOUBLE_EQ(r.camera.params[7], 1.76187114e-05);  // r2 = p2
  EXPECT_EQ(r.camera.num_distortion, 4);
  EXPECT_EQ(r.source.convention, "Kalibr cam0");
  ASSERT_EQ(r.source.notes.size(), 1u);
  EXPECT_NE(r.source.notes[0].find("cam1 not used"), std::string::npos);
}

TEST(CalibrationConventions, KalibrEquidistantAndNone) {
  const std::string equi = R"(cam0:
  camera_model: pinhole
  intrinsics: [380.8, 380.4, 640.1, 359.7]
  distortion_model: equidistant
  distortion_coeffs: [0.015, -0.004, 0.0006, -0.00008]
  resolution: [1280, 720]
  rostopic: /tool/image_raw
)";
  Read r = ReadText("camchain_equi.yaml", equi);
  ASSERT_TRUE(r.status.ok()) << r.status.message();
  EXPECT_EQ(r.camera.model, CameraModelType::kFisheye);
  EXPECT_DOUBLE_EQ(r.camera.params[5], -0.004);
  EXPECT_EQ(DescribeCalibration(r.camera, r.source)
                .rfind("camera: fisheye (Kannala-Brandt, 4 coefficients) 1280x720 from ", 0),
            0u);

  r = ReadText("camchain_none.yaml", R"(cam0:
  camera_model: pinhole
  intrinsics: [500, 500, 320, 240]
  distortion_model: none
  resolution: [640, 480]
)");
  ASSERT_TRUE(r.status.ok()) << r.status.message();
  EXPECT_EQ(r.camera.params[4], 0.0);
}

TEST(CalibrationConventions, KalibrModelsKerfDoesNotHaveAreRefused) {
  std::string text = kKalibrStereo;
  Replace(&text, "camera_model: pinhole", "camera_model: omni");
  ExpectRefused("camchain_omni.yaml", text, "cam0.camera_model 'omni' is not supported");
  text = kKalibrStereo;
  Replace(&text, "distortion_model: radtan", "distortion_model: fov");
  ExpectRefused("camchain_fov.yaml", text, "cam0.distortion_model 'fov'");
  text = kKalibrStereo;
  Replace(&text, "  rostopic: /cam0", "  line_delay: 3.0e-05\n  rostopic: /cam0");
  ExpectRefused("camchain_rs.yaml", text, "cam0.line_delay");
  text = kKalibrStereo;
  Replace(&text, "[458.654, 457.296, 367.215, 248.375]", "[458.654, 457.296, 99999, 248.375]");
  ExpectRefused("camchain_pu.yaml", text, "cam0.intrinsics[2] (pu)");
  text = kKalibrStereo;
  Replace(&text, "[458.654, 457.296, 367.215, 248.375]", "[458.654, 457.296, 367.2]");
  ExpectRefused("camchain_k3.yaml", text, "cam0.intrinsics must be [fu, fv, pu, pv]");
}

TEST(CalibrationConventions, UnknownKeysThatCouldChangeTheModelAreRefusedByName) {
  std::string base = kTslamFisheye;
  ExpectRefused("xi.yml", base + "xi: 0.93\n", "key 'xi'");
  ExpectRefused("camera_model.yml", base + "camera_model: omnidir\n", "key 'camera_model'");
  ExpectRefused("newk.yml",
                base +
                    "new_camera_matrix: !!opencv-matrix\n  rows: 3\n  cols: 3\n  dt: d\n"
                    "  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]\n",
                "key 'new_camera_matrix'");
  ExpectRefused("mirror.yml", base + "mirror_parameters:\n  xi: 1.2\n", "key 'mirror_parameters'");
  // Keys that do not touch the model are skipped.
  const Read r = ReadText("notes.yml", base + "operator: \"J. Doe\"\nreprojection_error: 0.2\n");
  EXPECT_TRUE(r.status.ok()) << r.status.message();
}

// Issue #13, item 4: calibrations that cannot be right are refused at load
// with the field named, not discovered as "no frame could be tracked".
std::string PinholeFile(const std::string& K, const std::string& D,
                        const std::string& width = "1280") {
  return "%YAML:1.0\n---\nimage_width: " + width +
         "\nimage_height: 720\ncamera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n"
         "   dt: d\n   data: [ " +
         K +
         " ]\ndistortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 5\n"
         "   dt: d\n   data: [ " +
         D + " ]\n";
}

const char* kK = "560., 0., 640., 0., 560., 360., 0., 0., 1.";
const char* kD = "-0.25, 0.075, 0.0002, 0.0002, -0.01";

TEST(CalibrationPlausibility, TheGoodFileLoads) {
  const Read r = ReadText("good.yml", PinholeFile(kK, kD));
  ASSERT_TRUE(r.status.ok()) << r.status.message();
}

TEST(CalibrationPlausibility, AbsurdValuesAreRefusedNamingTheField) {
  ExpectRefused("d1e200.yml", PinholeFile(kK, "1e200, 0.075, 0.0002, 0.0002, -0.01"),
                "distortion_coefficients[0] = 1e+200 is out of range");
  ExpectRefused("pp.yml", PinholeFile("560., 0., 99999., 0., 560., -5000., 0., 0., 1.", kD),
                "camera_matrix(0,2) (cx) (principal point x) 99999 is outside the image");
  ExpectRefused("pp_y.yml", PinholeFile("560., 0., 640., 0., 560., -5000., 0., 0., 1.", kD),
                "camera_matrix(1,2) (cy) (principal point y) -5000 is outside the image");
  ExpectRefused("fx0.yml", PinholeFile("0., 0., 640., 0., 560., 360., 0., 0., 1.", kD),
                "camera_matrix(0,0) (fx) must be positive");
  ExpectRefused("fy_neg.yml", PinholeFile("560., 0., 640., 0., -560., 360., 0., 0., 1.", kD),
                "camera_matrix(1,1) (fy) must be positive");
  ExpectRefused("fx_nan.yml", PinholeFile(".nan, 0., 640., 0., 560., 360., 0., 0., 1.", kD),
                "camera_matrix(0,0) is not finite");
  ExpectRefused("fx_tiny.yml", PinholeFile("0.01, 0., 640., 0., 560., 360., 0., 0., 1.", kD),
                "(fx) (focal length) must be in [1, 1e6]");
  ExpectRefused("aspect.yml", PinholeFile("560., 0., 640., 0., 5600., 360., 0., 0., 1.", kD),
                "(pixel aspect)");
  ExpectRefused("w0.yml", PinholeFile(kK, kD, "0"), "image_width must be positive");
  ExpectRefused("w_huge.yml", PinholeFile(kK, kD, "200000"), "image_width must be at most 65536");
}

TEST(CalibrationPlausibility, AModelThatFoldsInsideTheImageIsRefused) {
  // k1 = -1: r_d = r (1 - r^2) peaks at r_d = 0.385 (216 px at f = 560),
  // inside the 360 px to the nearest edge.
  ExpectRefused("fold.yml", PinholeFile(kK, "-1.0, 0., 0., 0., 0."),
                "distortion_coefficients: the lens model has no ray (it folds back)");
  // A fisheye whose theta_d turns back at theta = 0.47 rad, theta_d = 0.31
  // (176 px).
  ExpectRefused("fold_fisheye.yml",
                "image_width: 1280\nimage_height: 720\ndistortion_model: fisheye\n"
                "camera_matrix: !!opencv-matrix\n  rows: 3\n  cols: 3\n  dt: d\n"
                "  data: [560, 0, 640, 0, 560, 360, 0, 0, 1]\n"
                "distortion_coefficients: !!opencv-matrix\n  rows: 1\n  cols: 4\n  dt: d\n"
                "  data: [-1.5, 0, 0, 0]\n",
                "folds back");
  // A huge pincushion maps the whole image into a sliver of angles.
  ExpectRefused("scale.yml", PinholeFile(kK, "5000., 0., 0., 0., 0."),
                "the lens model scales radii by");
}

}  // namespace
}  // namespace kerf
