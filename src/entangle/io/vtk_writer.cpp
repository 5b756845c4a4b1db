#include "entangle/io/vtk_writer.hpp"

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <stdexcept>
#include <string_view>
#include <system_error>
#include <utility>

namespace entangle::io {
namespace {

// IntArray values are declared Int32 in the file; the header stores them as int.
static_assert(sizeof(int) == 4, "IntArray is written as Int32");

// Shortest representation that parses back to the same double (std::to_chars without a
// precision), so saved states can be compared bit for bit and files stay small.
void append_double(std::string& out, double value) {
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
  out.append(buffer, result.ptr);
}

void append_integer(std::string& out, std::int64_t value) {
  char buffer[24];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
  out.append(buffer, result.ptr);
}

// Names and file names come from user configuration and end up inside XML attributes.
void append_escaped(std::string& out, std::string_view text) {
  for (const char c : text) {
    switch (c) {
    case '&':
      out += "&amp;";
      break;
    case '<':
      out += "&lt;";
      break;
    case '>':
      out += "&gt;";
      break;
    case '"':
      out += "&quot;";
      break;
    case '\'':
      out += "&apos;";
      break;
    default:
      out += c;
      break;
    }
  }
}

std::string in_quotes(std::string_view text) {
  std::string out = "'";
  out.append(text);
  out += '\'';
  return out;
}

[[noreturn]] void fail(const std::string& path, const std::string& what) {
  throw std::runtime_error("write_vtp(" + in_quotes(path) + "): " + what);
}

// "nan"/"inf" are not portable in VTK's ASCII arrays (readers parsing with operator>> stop at
// them), so such a file would fail later inside ParaView; refuse it here with the location.
void fail_not_finite(const std::string& path, const std::string& where) {
  fail(path, where + " is not finite");
}

void check_array(const std::string& path, const DataArray& array, std::size_t count,
                 const char* kind, const char* count_name) {
  if (array.components < 1) {
    fail(path, std::string(kind) + " array " + in_quotes(array.name) + " has " +
                   std::to_string(array.components) + " components, expected at least 1");
  }
  const std::size_t expected = static_cast<std::size_t>(array.components) * count;
  if (array.values.size() != expected) {
    fail(path, std::string(kind) + " array " + in_quotes(array.name) + " has " +
                   std::to_string(array.values.size()) + " values, expected " +
                   std::to_string(expected) + " (" + std::to_string(array.components) +
                   " components x " + std::to_string(count) + " " + count_name + ")");
  }
  for (std::size_t i = 0; i < array.values.size(); ++i) {
    if (!std::isfinite(array.values[i])) {
      fail_not_finite(path, std::string(kind) + " array " + in_quotes(array.name) + " value " +
                                std::to_string(i));
    }
  }
}

void check_index(const std::string& path, int index, std::size_t num_points, const char* cell,
                 std::size_t cell_index) {
  if (index < 0 || static_cast<std::size_t>(index) >= num_points) {
    fail(path, std::string(cell) + " " + std::to_string(cell_index) + " refers to point " +
                   std::to_string(index) + ", but there are " + std::to_string(num_points) +
                   " points");
  }
}

// Everything is checked before the first byte is produced, so an inconsistent data set never
// replaces a good file from an earlier step.
void validate(const std::string& path, const PolyData& data) {
  const std::size_t num_points = data.points.size();
  const std::size_t num_cells = data.vertices.size() + data.polylines.size();
  for (std::size_t p = 0; p < num_points; ++p) {
    if (!data.points[p].allFinite()) {
      fail_not_finite(path, "point " + std::to_string(p));
    }
  }
  for (std::size_t v = 0; v < data.vertices.size(); ++v) {
    check_index(path, data.vertices[v], num_points, "vertex cell", v);
  }
  for (std::size_t l = 0; l < data.polylines.size(); ++l) {
    for (const int index : data.polylines[l]) {
      check_index(path, index, num_points, "polyline", l);
    }
  }
  for (const DataArray& array : data.point_data) {
    check_array(path, array, num_points, "point data", "points");
  }
  for (const DataArray& array : data.cell_data) {
    check_array(path, array, num_cells, "cell data", "cells");
  }
  for (const IntArray& array : data.cell_int_data) {
    if (array.values.size() != num_cells) {
      fail(path, "cell data array " + in_quotes(array.name) + " has " +
                     std::to_string(array.values.size()) + " values, expected " +
                     std::to_string(num_cells) +
                     " (one per cell: " + std::to_string(data.vertices.size()) + " vertices + " +
                     std::to_string(data.polylines.size()) + " polylines)");
    }
  }
}

void open_data_array(std::string& out, const char* type, std::string_view name, int components) {
  out += "        <DataArray type=\"";
  out += type;
  out += "\" Name=\"";
  append_escaped(out, name);
  out += "\" NumberOfComponents=\"";
  append_integer(out, components);
  out += "\" format=\"ascii\">\n";
}

void close_data_array(std::string& out) {
  out += "        </DataArray>\n";
}

// One tuple per line keeps files diffable and easy to inspect by eye.
void append_doubles(std::string& out, const std::vector<double>& values, int components) {
  const std::size_t step = static_cast<std::size_t>(components);
  for (std::size_t i = 0; i < values.size(); i += step) {
    out += "         ";
    for (std::size_t k = 0; k < step; ++k) {
      out += ' ';
      append_double(out, values[i + k]);
    }
    out += '\n';
  }
}

void append_int_array(std::string& out, const IntArray& array) {
  open_data_array(out, "Int32", array.name, 1);
  for (const int value : array.values) {
    out += "          ";
    append_integer(out, value);
    out += '\n';
  }
  close_data_array(out);
}

void append_cells(std::string& out, const char* tag, const PolyData& data, bool vertices) {
  out += "      <";
  out += tag;
  out += ">\n";
  open_data_array(out, "Int64", "connectivity", 1);
  if (vertices) {
    for (const int index : data.vertices) {
      out += "          ";
      append_integer(out, index);
      out += '\n';
    }
  } else {
    for (const std::vector<int>& line : data.polylines) {
      out += "         ";
      for (const int index : line) {
        out += ' ';
        append_integer(out, index);
      }
      out += '\n';
    }
  }
  close_data_array(out);
  open_data_array(out, "Int64", "offsets", 1);
  std::int64_t offset = 0;
  const std::size_t count = vertices ? data.vertices.size() : data.polylines.size();
  for (std::size_t c = 0; c < count; ++c) {
    offset += vertices ? 1 : static_cast<std::int64_t>(data.polylines[c].size());
    out += "          ";
    append_integer(out, offset);
    out += '\n';
  }
  close_data_array(out);
  out += "      </";
  out += tag;
  out += ">\n";
}

std::size_t estimated_size(const PolyData& data) {
  // About 25 characters per double and 10 per index: one allocation for typical files.
  constexpr std::size_t per_double = 25;
  constexpr std::size_t per_index = 10;
  std::size_t size = 4096 + data.points.size() * (3 * per_double + 12);
  size += data.vertices.size() * 2 * (per_index + 12);
  for (const std::vector<int>& line : data.polylines) {
    size += (line.size() + 1) * per_index + 24;
  }
  for (const DataArray& array : data.point_data) {
    size += 256 + array.values.size() * per_double + data.points.size() * 12;
  }
  for (const DataArray& array : data.cell_data) {
    size += 256 + array.values.size() * per_double +
            (data.vertices.size() + data.polylines.size()) * 12;
  }
  for (const IntArray& array : data.cell_int_data) {
    size += 256 + array.values.size() * (per_index + 12);
  }
  return size;
}

std::string format_vtp(const PolyData& data) {
  std::string out;
  out.reserve(estimated_size(data));
  out += "<?xml version=\"1.0\"?>\n";
  out += "<VTKFile type=\"PolyData\" version=\"0.1\" byte_order=\"LittleEndian\">\n";
  out += "  <PolyData>\n";
  out += "    <Piece NumberOfPoints=\"";
  append_integer(out, static_cast<std::int64_t>(data.points.size()));
  out += "\" NumberOfVerts=\"";
  append_integer(out, static_cast<std::int64_t>(data.vertices.size()));
  out += "\" NumberOfLines=\"";
  append_integer(out, static_cast<std::int64_t>(data.polylines.size()));
  out += "\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n";

  // Section order follows VTK's own writer: PointData, CellData, Points, Verts, Lines.
  out += "      <PointData>\n";
  for (const DataArray& array : data.point_data) {
    open_data_array(out, "Float64", array.name, array.components);
    append_doubles(out, array.values, array.components);
    close_data_array(out);
  }
  out += "      </PointData>\n";

  out += "      <CellData>\n";
  for (const DataArray& array : data.cell_data) {
    open_data_array(out, "Float64", array.name, array.components);
    append_doubles(out, array.values, array.components);
    close_data_array(out);
  }
  for (const IntArray& array : data.cell_int_data) {
    append_int_array(out, array);
  }
  out += "      </CellData>\n";

  out += "      <Points>\n";
  open_data_array(out, "Float64", "Points", 3);
  for (const Eigen::Vector3d& point : data.points) {
    out += "         ";
    for (int k = 0; k < 3; ++k) {
      out += ' ';
      append_double(out, point[k]);
    }
    out += '\n';
  }
  close_data_array(out);
  out += "      </Points>\n";

  append_cells(out, "Verts", data, true);
  append_cells(out, "Lines", data, false);

  out += "    </Piece>\n";
  out += "  </PolyData>\n";
  out += "</VTKFile>\n";
  return out;
}

// Writes beside the target and renames over it, so a reader (ParaView polling the output
// folder, or a run killed mid-write) sees either the old file or the new one, never half.
void write_atomically(const std::string& path, const std::string& text, const char* who) {
  const std::string temporary = path + ".tmp";
  const auto failure = [&](const std::string& what) {
    std::error_code ignored;
    std::filesystem::remove(temporary, ignored);
    return std::runtime_error(std::string(who) + ": cannot write " + in_quotes(path) + ": " + what);
  };

  std::FILE* file = std::fopen(temporary.c_str(), "wb");
  if (file == nullptr) {
    const int error = errno;
    throw failure("cannot open " + in_quotes(temporary) + ": " + std::strerror(error));
  }
  bool ok = std::fwrite(text.data(), 1, text.size(), file) == text.size();
  int error = ok ? 0 : errno;
  if (std::fflush(file) != 0 && ok) {
    ok = false;
    error = errno;
  }
  if (std::fclose(file) != 0 && ok) {
    ok = false;
    error = errno;
  }
  if (!ok) {
    throw failure("writing " + in_quotes(temporary) + " failed: " + std::strerror(error));
  }

  std::error_code ec;
  std::filesystem::rename(temporary, path, ec);
  if (ec) {
    throw failure("renaming " + in_quotes(temporary) + " failed: " + ec.message());
  }
}

} // namespace

void write_vtp(const std::string& path, const PolyData& data) {
  validate(path, data);
  write_atomically(path, format_vtp(data), "write_vtp");
}

PvdCollection::PvdCollection(std::string path) : path_(std::move(path)) {}

void PvdCollection::add(double time, const std::string& file) {
  // A non-finite timestep would make the whole collection unreadable, not just this entry.
  if (!std::isfinite(time)) {
    throw std::runtime_error("PvdCollection(" + in_quotes(path_) + "): time of " + in_quotes(file) +
                             " is not finite");
  }
  entries_.emplace_back(time, file);
}

void PvdCollection::write() const {
  std::string out;
  out.reserve(256 + entries_.size() * (80 + 32));
  out += "<?xml version=\"1.0\"?>\n";
  out += "<VTKFile type=\"Collection\" version=\"0.1\">\n";
  out += "  <Collection>\n";
  for (const auto& [time, file] : entries_) {
    out += "    <DataSet timestep=\"";
    append_double(out, time);
    out += "\" group=\"\" part=\"0\" file=\"";
    append_escaped(out, file);
    out += "\"/>\n";
  }
  out += "  </Collection>\n";
  out += "</VTKFile>\n";
  write_atomically(path_, out, "PvdCollection::write");
}

} // namespace entangle::io
