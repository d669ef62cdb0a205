#include "headforge/core/volume.h"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <limits>

#include "headforge/core/errors.h"

namespace headforge {

const char* voxel_type_name(VoxelType t) {
  switch (t) {
    case VoxelType::UInt8: return "uint8";
    case VoxelType::Int8: return "int8";
    case VoxelType::UInt16: return "uint16";
    case VoxelType::Int16: return "int16";
    case VoxelType::UInt32: return "uint32";
    case VoxelType::Int32: return "int32";
    case VoxelType::Float32: return "float32";
    case VoxelType::Float64: return "float64";
  }
  return "unknown";
}

Eigen::Vector3d Volume::physical_to_index(const Eigen::Vector3d& p) const {
  return index_to_physical_matrix().inverse() * (p - origin);
}

std::array<float, 2> value_range(const Volume& volume) {
  if (volume.data.empty()) throw InvalidInput("value_range: the volume is empty");
  float lo = std::numeric_limits<float>::infinity();
  float hi = -std::numeric_limits<float>::infinity();
  for (float v : volume.data) {
    if (std::isnan(v)) continue;
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  return {lo, hi};
}

void validate_volume(const Volume& volume, const std::string& what) {
  if (volume.dims[0] <= 0 || volume.dims[1] <= 0 || volume.dims[2] <= 0)
    throw InvalidInput(what + ": the volume is empty (size " + std::to_string(volume.dims[0]) + " x " +
                       std::to_string(volume.dims[1]) + " x " + std::to_string(volume.dims[2]) + ")");
  if (volume.data.size() != volume.num_voxels())
    throw InvalidInput(what + ": the volume holds " + std::to_string(volume.data.size()) + " values but its size needs " +
                       std::to_string(volume.num_voxels()));
  for (int a = 0; a < 3; ++a)
    if (!(volume.spacing[a] > 0.0) || !std::isfinite(volume.spacing[a]))
      throw InvalidInput(what + ": voxel spacing must be positive and finite");
  if (!volume.origin.allFinite() || !volume.direction.allFinite() || std::abs(volume.direction.determinant()) < 1e-9)
    throw InvalidInput(what + ": the volume's origin or direction matrix is invalid");
}

}  // namespace headforge

namespace headforge {

Volume downsample(const Volume& volume, const std::array<int, 3>& factors) {
  validate_volume(volume, "downsample");
  for (int a = 0; a < 3; ++a)
    if (factors[a] < 1) throw InvalidInput("downsample: factors must be at least 1");
  Volume out;
  for (int a = 0; a < 3; ++a) out.dims[a] = (volume.dims[a] + factors[a] - 1) / factors[a];
  out.spacing = volume.spacing.cwiseProduct(Eigen::Vector3d(factors[0], factors[1], factors[2]));
  out.direction = volume.direction;
  out.source_type = volume.source_type;
  const Eigen::Vector3d first_centre(0.5 * (factors[0] - 1), 0.5 * (factors[1] - 1), 0.5 * (factors[2] - 1));
  out.origin = volume.index_to_physical(first_centre);
  out.data.assign(out.num_voxels(), 0.0f);
  for (int k = 0; k < out.dims[2]; ++k)
    for (int j = 0; j < out.dims[1]; ++j)
      for (int i = 0; i < out.dims[0]; ++i) {
        double sum = 0;
        int count = 0;
        for (int c = k * factors[2]; c < std::min(volume.dims[2], (k + 1) * factors[2]); ++c)
          for (int b = j * factors[1]; b < std::min(volume.dims[1], (j + 1) * factors[1]); ++b)
            for (int a = i * factors[0]; a < std::min(volume.dims[0], (i + 1) * factors[0]); ++a) {
              sum += volume.at(a, b, c);
              ++count;
            }
        out.at(i, j, k) = static_cast<float>(sum / count);
      }
  return out;
}

}  // namespace headforge
