#pragma once
// A scalar 3-D image (a CT or MR volume) with its physical geometry.
//
// Coordinates: voxel (i, j, k) has its centre at the physical point
//   p = origin + direction · (spacing ∘ (i, j, k))
// in millimetres, in the patient coordinate system of the file. Readers in
// io/volume_io.h return LPS patient coordinates (+x towards the patient's
// left, +y posterior, +z superior), the convention of DICOM and ITK; NIfTI's
// RAS is converted to it by the reader. Files without orientation (INR) get
// the identity direction and a zero origin.
#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <string>
#include <vector>

#include "headforge/core/voxel_type.h"

namespace headforge {

struct Volume {
  /// Number of voxels along i, j, k (x fastest in memory).
  std::array<int, 3> dims{0, 0, 0};
  /// Voxel size along i, j, k in millimetres (positive).
  Eigen::Vector3d spacing = Eigen::Vector3d::Ones();
  /// Physical position of voxel (0, 0, 0)'s centre, millimetres.
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  /// Columns are the physical unit directions of the i, j, k axes.
  Eigen::Matrix3d direction = Eigen::Matrix3d::Identity();
  /// dims[0]·dims[1]·dims[2] values; voxel (i, j, k) at i + nx·(j + ny·k).
  std::vector<float> data;
  /// Pixel type of the source (used when writing back).
  VoxelType source_type = VoxelType::Float32;

  std::size_t num_voxels() const {
    return static_cast<std::size_t>(dims[0]) * static_cast<std::size_t>(dims[1]) * static_cast<std::size_t>(dims[2]);
  }
  bool empty() const { return num_voxels() == 0; }
  std::size_t index(int i, int j, int k) const {
    return static_cast<std::size_t>(i) +
           static_cast<std::size_t>(dims[0]) * (static_cast<std::size_t>(j) + static_cast<std::size_t>(dims[1]) * k);
  }
  float at(int i, int j, int k) const { return data[index(i, j, k)]; }
  float& at(int i, int j, int k) { return data[index(i, j, k)]; }

  /// 3×3 matrix A with p = origin + A · (i, j, k): direction · diag(spacing).
  Eigen::Matrix3d index_to_physical_matrix() const { return direction * spacing.asDiagonal(); }
  /// Physical point of a (possibly fractional) continuous index.
  Eigen::Vector3d index_to_physical(const Eigen::Vector3d& ijk) const {
    return origin + index_to_physical_matrix() * ijk;
  }
  /// Continuous index of a physical point.
  Eigen::Vector3d physical_to_index(const Eigen::Vector3d& p) const;
};

/// Minimum and maximum voxel value (NaNs ignored). Throws InvalidInput for an empty volume.
std::array<float, 2> value_range(const Volume& volume);

/// Throws InvalidInput naming `what` if the volume is empty, the data size does
/// not match dims, a spacing is not positive and finite, or the direction is
/// singular.
void validate_volume(const Volume& volume, const std::string& what);

}  // namespace headforge

namespace headforge {

/// Block-average downsampling by integer factors per axis (≥ 1): output voxel
/// (i, j, k) is the mean of the input block starting at factors ∘ (i, j, k)
/// (partial blocks at the far borders average what they hold). Spacing grows
/// by the factors; the origin moves to the first block's centre.
/// Throws InvalidInput for a factor < 1 or an invalid volume.
Volume downsample(const Volume& volume, const std::array<int, 3>& factors);

}  // namespace headforge
