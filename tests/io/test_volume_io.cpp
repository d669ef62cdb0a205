// Volume reading and writing: the shared CT, round trips through every
// format, DICOM series checks, and the error cases.
#include <Eigen/Geometry>
#include <cstdlib>

#include "headforge/core/errors.h"
#include "headforge/io/volume_io.h"
#include "helpers.h"

namespace fs = std::filesystem;
using namespace headforge;
using namespace headforge::io;

namespace {

/// A small volume with an oblique direction, an offset origin and distinct values.
Volume synthetic(bool integral) {
  Volume v;
  v.dims = {7, 5, 4};
  v.spacing = Eigen::Vector3d(0.8, 1.1, 2.5);
  v.origin = Eigen::Vector3d(-12.5, 30.0, 101.25);
  v.direction = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  v.data.resize(v.num_voxels());
  for (std::size_t i = 0; i < v.data.size(); ++i)
    v.data[i] = integral ? static_cast<float>(int(i * 37 % 2001) - 1000) : 0.25f * float(i) - 3.1f;
  v.source_type = integral ? VoxelType::Int16 : VoxelType::Float32;
  return v;
}

void expect_same(const Volume& a, const Volume& b, double tol_geom = 1e-5) {
  ASSERT_EQ(a.dims, b.dims);
  EXPECT_LT((a.spacing - b.spacing).cwiseAbs().maxCoeff(), tol_geom);
  EXPECT_LT((a.origin - b.origin).cwiseAbs().maxCoeff(), tol_geom);
  EXPECT_LT((a.direction - b.direction).cwiseAbs().maxCoeff(), tol_geom);
  ASSERT_EQ(a.data.size(), b.data.size());
  double max_diff = 0;
  for (std::size_t i = 0; i < a.data.size(); ++i) max_diff = std::max(max_diff, double(std::abs(a.data[i] - b.data[i])));
  EXPECT_EQ(max_diff, 0.0);
}

}  // namespace

TEST(VolumeIo, ReadsSharedCtWithGeometry) {
  HEADFORGE_REQUIRE_DATA(path, "ct/head_ct.nrrd");
  const Volume v = read_volume(path);
  EXPECT_EQ(v.dims, (std::array<int, 3>{256, 256, 113}));
  EXPECT_DOUBLE_EQ(v.spacing[0], 1.0);
  EXPECT_DOUBLE_EQ(v.spacing[1], 1.0);
  EXPECT_DOUBLE_EQ(v.spacing[2], 2.0);
  EXPECT_TRUE(v.origin.isZero());
  EXPECT_TRUE(v.direction.isIdentity());
  EXPECT_EQ(v.source_type, VoxelType::Int16);
  // SOURCE.md: values 0..3272, exactly 25 outside the reconstruction circle.
  const auto range = value_range(v);
  EXPECT_EQ(range[0], 0.0f);
  EXPECT_EQ(range[1], 3272.0f);
  EXPECT_EQ(v.at(0, 0, 50), 25.0f);
  // The last voxel's centre is at (255, 255, 224) mm.
  EXPECT_TRUE(v.index_to_physical(Eigen::Vector3d(255, 255, 112)).isApprox(Eigen::Vector3d(255, 255, 224)));
}

TEST(VolumeIo, RoundTripsEveryFormat) {
  test::TempDir tmp;
  for (const bool integral : {true, false}) {
    const Volume v = synthetic(integral);
    for (const std::string ext : {".nii", ".nii.gz", ".nrrd", ".nhdr", ".mha", ".mhd"}) {
      SCOPED_TRACE(ext + (integral ? " int16" : " float"));
      const fs::path p = tmp / ("vol" + std::string(integral ? "_i" : "_f") + ext);
      write_volume(v, p);
      const Volume back = read_volume(p);
      expect_same(v, back);
      EXPECT_EQ(back.source_type, integral ? VoxelType::Int16 : VoxelType::Float32);
    }
  }
  // No temporary folders are left behind.
  for (const auto& e : fs::directory_iterator(tmp.path()))
    EXPECT_EQ(e.path().filename().string().rfind(".headforge_tmp", 0), std::string::npos) << e.path();
}

TEST(VolumeIo, SharedCtNiftiRoundTrip) {
  HEADFORGE_REQUIRE_DATA(path, "ct/head_ct.nrrd");
  test::TempDir tmp;
  const Volume v = read_volume(path);
  write_volume(v, tmp / "ct.nii.gz");
  expect_same(v, read_volume(tmp / "ct.nii.gz"));
}

TEST(VolumeIo, ReadsCgalSkullInr) {
  HEADFORGE_REQUIRE_CGAL_DEMO(skull, "data/images/skull_2.9.inr");
  test::TempDir tmp;
  const Volume v = read_volume(skull);
  EXPECT_EQ(v.dims, (std::array<int, 3>{64, 64, 64}));
  EXPECT_NEAR(v.spacing[0], 3.943050, 1e-9);
  EXPECT_NEAR(v.spacing[2], 3.650790, 1e-9);
  EXPECT_EQ(v.source_type, VoxelType::Float32);
  const auto range = value_range(v);
  // The skull's iso-value 2.9 lies inside the data range.
  EXPECT_LT(range[0], 2.9f);
  EXPECT_GT(range[1], 2.9f);
  // INR write/read round trip (float32).
  write_volume(v, tmp / "copy.inr");
  expect_same(v, read_volume(tmp / "copy.inr"));
}

TEST(VolumeIo, DicomSeriesRoundTripAndMissingSlice) {
  test::TempDir tmp;
  Volume v = synthetic(true);
  v.dims = {12, 9, 6};
  v.data.resize(v.num_voxels());
  for (std::size_t i = 0; i < v.data.size(); ++i) v.data[i] = float(int(i % 500) - 200);
  write_dicom_series(v, tmp / "series");
  DicomSeriesInfo info;
  const Volume back = read_dicom_series(tmp / "series", "", &info);
  EXPECT_EQ(info.files.size(), 6u);
  EXPECT_NEAR(info.slice_spacing, 2.5, 1e-6);
  expect_same(v, back, 1e-4);
  // read_volume dispatches folders to the DICOM reader.
  expect_same(v, read_volume(tmp / "series"), 1e-4);

  // Remove a middle slice: the gap must be reported, not silently bridged.
  fs::remove(tmp / "series" / "slice_0003.dcm");
  try {
    read_volume(tmp / "series");
    FAIL() << "expected InvalidInput";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("missing"), std::string::npos) << e.what();
  }
}

TEST(VolumeIo, ClearErrors) {
  test::TempDir tmp;
  EXPECT_THROW(read_volume(tmp / "absent.nrrd"), IoError);
  test::write_text(tmp / "garbage.nrrd", "this is not a volume");
  EXPECT_THROW(read_volume(tmp / "garbage.nrrd"), Error);
  test::write_text(tmp / "flat.nrrd",
                   std::string("NRRD0004\ntype: uchar\ndimension: 2\nsizes: 4 4\nencoding: raw\n\n") + std::string(16, 'a'));
  try {
    read_volume(tmp / "flat.nrrd");
    FAIL() << "expected InvalidInput";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("dimensions"), std::string::npos) << e.what();
  }
  test::write_text(tmp / "rgb.nrrd",
                   std::string("NRRD0004\ntype: uchar\ndimension: 4\nsizes: 3 2 2 2\nkinds: RGB-color domain domain "
                               "domain\nencoding: raw\n\n") +
                       std::string(24, 'a'));
  try {
    read_volume(tmp / "rgb.nrrd");
    FAIL() << "expected InvalidInput";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("unsupported pixel type"), std::string::npos) << e.what();
  }
  test::write_text(tmp / "short.inr", "#INRIMAGE-4#{\nXDIM=4\nYDIM=4\nZDIM=4\nTYPE=float\nPIXSIZE=32 bits\n##}\n" +
                                          std::string(200, '\n') + "abc");
  EXPECT_THROW(read_volume(tmp / "short.inr"), InvalidInput);
  Volume empty;
  EXPECT_THROW(write_volume(empty, tmp / "e.nii"), InvalidInput);
  EXPECT_THROW(write_volume(synthetic(false), tmp / "v.xyz"), InvalidInput);
  fs::create_directories(tmp / "nodicom");
  test::write_text(tmp / "nodicom" / "readme.txt", "nothing");
  EXPECT_THROW(read_volume(tmp / "nodicom"), InvalidInput);
}
