#include "headforge/io/vtu.h"

#include <cmath>
#include <sstream>

#include "headforge/core/errors.h"
#include "headforge/io/file_util.h"

namespace headforge::io {
namespace {

int points_per_cell(VtkCellType t) {
  switch (t) {
    case VtkCellType::Triangle: return 3;
    case VtkCellType::Tetra: return 4;
    case VtkCellType::Wedge: return 6;
  }
  return 0;
}

void write_scalars(std::ostringstream& out, const std::vector<std::pair<std::string, Eigen::VectorXd>>& arrays) {
  for (const auto& [name, values] : arrays) {
    out << "        <DataArray type=\"Float64\" Name=\"" << name << "\" format=\"ascii\">\n         ";
    for (Eigen::Index i = 0; i < values.size(); ++i) out << ' ' << values[i];
    out << "\n        </DataArray>\n";
  }
}

void check_name(const std::string& name, const std::filesystem::path& path) {
  if (name.empty() || name.find_first_of("\"<>&") != std::string::npos)
    throw InvalidInput(display_name(path) + ": array name '" + name + "' is empty or holds XML markup");
}

}  // namespace

void write_vtu(const std::filesystem::path& path, const VtuGrid& grid) {
  const Eigen::Index np = grid.points.rows(), nc = grid.cells.rows();
  const int per_cell = points_per_cell(grid.cell_type);
  if (nc > 0 && grid.cells.cols() != per_cell)
    throw InvalidInput(display_name(path) + ": cells have " + std::to_string(grid.cells.cols()) +
                       " point ids, the cell type needs " + std::to_string(per_cell));
  if (nc > 0 && (grid.cells.minCoeff() < 0 || grid.cells.maxCoeff() >= np))
    throw InvalidInput(display_name(path) + ": a cell refers to a point id outside 0.." + std::to_string(np - 1));
  if (!grid.points.allFinite()) throw InvalidInput(display_name(path) + ": points hold NaN or Inf");
  for (const auto& [name, v] : grid.point_scalars) {
    check_name(name, path);
    if (v.size() != np) throw InvalidInput(display_name(path) + ": point array '" + name + "' has the wrong size");
  }
  for (const auto& [name, v] : grid.cell_scalars) {
    check_name(name, path);
    if (v.size() != nc) throw InvalidInput(display_name(path) + ": cell array '" + name + "' has the wrong size");
  }

  std::ostringstream out;
  out.precision(17);
  out << "<?xml version=\"1.0\"?>\n"
         "<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n"
         "  <UnstructuredGrid>\n"
      << "    <Piece NumberOfPoints=\"" << np << "\" NumberOfCells=\"" << nc << "\">\n";
  out << "      <PointData" << (grid.point_scalars.empty() ? "" : " Scalars=\"" + grid.point_scalars[0].first + "\"")
      << ">\n";
  write_scalars(out, grid.point_scalars);
  out << "      </PointData>\n";
  out << "      <CellData" << (grid.cell_scalars.empty() ? "" : " Scalars=\"" + grid.cell_scalars[0].first + "\"")
      << ">\n";
  write_scalars(out, grid.cell_scalars);
  out << "      </CellData>\n";
  out << "      <Points>\n        <DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">\n";
  for (Eigen::Index i = 0; i < np; ++i)
    out << "          " << grid.points(i, 0) << ' ' << grid.points(i, 1) << ' ' << grid.points(i, 2) << '\n';
  out << "        </DataArray>\n      </Points>\n      <Cells>\n";
  out << "        <DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">\n";
  for (Eigen::Index c = 0; c < nc; ++c) {
    out << "         ";
    for (int k = 0; k < per_cell; ++k) out << ' ' << grid.cells(c, k);
    out << '\n';
  }
  out << "        </DataArray>\n        <DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n         ";
  for (Eigen::Index c = 0; c < nc; ++c) out << ' ' << (c + 1) * per_cell;
  out << "\n        </DataArray>\n        <DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">\n         ";
  for (Eigen::Index c = 0; c < nc; ++c) out << ' ' << static_cast<int>(grid.cell_type);
  out << "\n        </DataArray>\n      </Cells>\n    </Piece>\n  </UnstructuredGrid>\n</VTKFile>\n";
  write_file_atomic(path, out.str());
}

}  // namespace headforge::io
