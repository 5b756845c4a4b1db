#pragma once
/// @file
/// Minimal writers for ParaView: VTK XML PolyData (.vtp) and collections (.pvd).
/// No physics here: callers fill a PolyData with points, vertices/polylines and fields.

#include <Eigen/Core>

#include <string>
#include <vector>

namespace entangle::io {

/// A named field with `components` values per point (or per cell), stored flat.
struct DataArray {
  std::string name;
  int components = 1;
  std::vector<double> values; ///< size = components * count
};

/// Integer cell data (ids, states), stored as Int32 in the file.
struct IntArray {
  std::string name;
  std::vector<int> values; ///< one per cell
};

/// A polygonal data set: points, vertex cells and polyline cells. Cell data is given for
/// all cells in the order: all vertex cells first, then all polylines (VTK's order).
struct PolyData {
  std::vector<Eigen::Vector3d> points;
  std::vector<int> vertices;               ///< one point index per vertex cell
  std::vector<std::vector<int>> polylines; ///< point indices of each polyline
  std::vector<DataArray> point_data;
  std::vector<DataArray> cell_data;
  std::vector<IntArray> cell_int_data;
};

/// Writes `data` as an ASCII VTK XML PolyData file, atomically (a temporary file, then a
/// rename). Throws std::runtime_error on I/O failure or inconsistent array sizes.
void write_vtp(const std::string& path, const PolyData& data);

/// A ParaView collection: one entry per saved step, written whole on every `write` so that
/// a run stopped at any time leaves a readable .pvd.
class PvdCollection {
public:
  explicit PvdCollection(std::string path);
  /// Adds a step; `file` is relative to the .pvd's folder.
  void add(double time, const std::string& file);
  /// Rewrites the .pvd (atomically).
  void write() const;
  const std::string& path() const { return path_; }
  /// The steps added so far: (time, file), in order.
  const std::vector<std::pair<double, std::string>>& entries() const { return entries_; }

private:
  std::string path_;
  std::vector<std::pair<double, std::string>> entries_;
};

} // namespace entangle::io
