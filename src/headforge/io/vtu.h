#pragma once
// VTK XML UnstructuredGrid (.vtu) output for volume elements, the format
// ParaView and VTK read. Written as ASCII (self-describing, diff-able; a
// 10,000-wedge head model is a few MB), atomically (temporary + rename).
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "headforge/core/mesh.h"

namespace headforge::io {

/// VTK cell type numbers used here (vtkCellType.h).
enum class VtkCellType : int { Triangle = 5, Tetra = 10, Wedge = 13 };

struct VtuGrid {
  RowMatX3d points;
  /// Cells of one type: each row lists the point ids in VTK's order.
  Eigen::Matrix<int, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> cells;
  VtkCellType cell_type = VtkCellType::Wedge;
  /// Named scalar arrays per point (#points) and per cell (#cells).
  std::vector<std::pair<std::string, Eigen::VectorXd>> point_scalars;
  std::vector<std::pair<std::string, Eigen::VectorXd>> cell_scalars;
};

/// Writes `grid` to `path`. Throws InvalidInput for inconsistent sizes or
/// point ids out of range, IoError if the file cannot be written.
void write_vtu(const std::filesystem::path& path, const VtuGrid& grid);

}  // namespace headforge::io
