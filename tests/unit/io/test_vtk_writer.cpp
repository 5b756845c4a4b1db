#include "entangle/io/vtk_writer.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using entangle::io::DataArray;
using entangle::io::IntArray;
using entangle::io::PolyData;
using entangle::io::PvdCollection;
using entangle::io::write_vtp;

namespace {

std::string read_text(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

std::size_t count_of(const std::string& text, const std::string& needle) {
  std::size_t count = 0;
  for (std::size_t at = text.find(needle); at != std::string::npos;
       at = text.find(needle, at + needle.size())) {
    ++count;
  }
  return count;
}

// The opening tag's attributes and the body of one DataArray, located by its Name.
struct ArrayText {
  std::string attributes;
  std::string body;
};

// Searches after `from` (e.g. "<Lines>"), since connectivity and offsets occur in both
// <Verts> and <Lines>.
ArrayText find_array(const std::string& text, const std::string& name,
                     const std::string& from = "") {
  const std::size_t start = from.empty() ? 0 : text.find(from);
  if (start == std::string::npos) {
    ADD_FAILURE() << "section " << from << " not found";
    return {};
  }
  const std::size_t name_at = text.find("Name=\"" + name + "\"", start);
  if (name_at == std::string::npos) {
    ADD_FAILURE() << "array " << name << " not found";
    return {};
  }
  const std::size_t open = text.rfind("<DataArray", name_at);
  const std::size_t close = text.find('>', name_at);
  const std::size_t end = text.find("</DataArray>", close);
  return {text.substr(open, close - open), text.substr(close + 1, end - close - 1)};
}

std::vector<double> parse_doubles(const std::string& body) {
  std::vector<double> values;
  std::istringstream in(body);
  std::string token;
  while (in >> token) {
    double value = 0.0;
    const auto result = std::from_chars(token.data(), token.data() + token.size(), value);
    EXPECT_EQ(result.ec, std::errc()) << token;
    EXPECT_EQ(result.ptr, token.data() + token.size()) << token;
    values.push_back(value);
  }
  return values;
}

std::vector<long long> parse_integers(const std::string& body) {
  std::vector<long long> values;
  std::istringstream in(body);
  long long value = 0;
  while (in >> value) {
    values.push_back(value);
  }
  EXPECT_TRUE(in.eof()) << "non-integer text in: " << body;
  return values;
}

bool has_attribute(const std::string& attributes, const std::string& name,
                   const std::string& value) {
  return attributes.find(" " + name + "=\"" + value + "\"") != std::string::npos;
}

// Two polylines (0-1-2 and 3-4) and one vertex cell on point 5; values chosen so that a
// short or fixed-precision printout would lose bits.
PolyData sample() {
  PolyData data;
  data.points = {{0.1, 0.2, 0.3},  {1.0 / 3.0, -2.0 / 3.0, 1e-300},
                 {2.0, 3.0, 4.0},  {std::nextafter(1.0, 2.0), -0.0, 6.02214076e23},
                 {5.0, 5.5, 6.25}, {-7.0, 8.0, 9.0}};
  data.vertices = {5};
  data.polylines = {{0, 1, 2}, {3, 4}};
  DataArray velocity{"velocity", 3, {}};
  for (int i = 0; i < 18; ++i) {
    velocity.values.push_back(0.1 * i);
  }
  data.point_data.push_back(velocity);
  data.point_data.push_back({"temperature", 1, {1, 2, 3, 4, 5, std::acos(-1.0)}});
  data.cell_data.push_back({"tension", 1, {0.5, 1.0 / 7.0, -3.5}});
  data.cell_data.push_back({"director", 2, {1, 0, 0, 1, 0.6, 0.8}});
  data.cell_int_data.push_back({"fibre_id", {-1, 0, 1}});
  return data;
}

bool python_available() {
  return std::system("python3 --version > /dev/null 2>&1") == 0;
}

bool well_formed_xml(const fs::path& path) {
  const std::string command =
      "python3 -c \"import xml.dom.minidom,sys; xml.dom.minidom.parse(sys.argv[1])\" '" +
      path.string() + "'";
  return std::system(command.c_str()) == 0;
}

class VtkWriterTest : public ::testing::Test {
protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    const auto stamp = std::chrono::steady_clock::now().time_since_epoch().count();
    dir_ = fs::temp_directory_path() /
           ("entangle_vtk_" + std::string(info->name()) + "_" + std::to_string(stamp));
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ignored;
    fs::remove_all(dir_, ignored);
  }
  std::vector<std::string> files_in_dir() const {
    std::vector<std::string> names;
    for (const auto& entry : fs::directory_iterator(dir_)) {
      names.push_back(entry.path().filename().string());
    }
    return names;
  }

  fs::path dir_;
};

TEST_F(VtkWriterTest, WritesPieceCountsAndCells) {
  const fs::path path = dir_ / "step.vtp";
  write_vtp(path.string(), sample());
  const std::string text = read_text(path);

  EXPECT_EQ(text.rfind("<?xml version=\"1.0\"?>", 0), 0u);
  EXPECT_NE(text.find("<VTKFile type=\"PolyData\" version=\"0.1\" byte_order=\"LittleEndian\">"),
            std::string::npos);
  EXPECT_NE(text.find("<Piece NumberOfPoints=\"6\" NumberOfVerts=\"1\" NumberOfLines=\"2\""),
            std::string::npos);
  EXPECT_EQ(count_of(text, "<Piece "), 1u);

  const ArrayText vert_conn = find_array(text, "connectivity", "<Verts>");
  const ArrayText vert_offsets = find_array(text, "offsets", "<Verts>");
  EXPECT_TRUE(has_attribute(vert_conn.attributes, "type", "Int64"));
  EXPECT_EQ(parse_integers(vert_conn.body), (std::vector<long long>{5}));
  EXPECT_EQ(parse_integers(vert_offsets.body), (std::vector<long long>{1}));

  const ArrayText line_conn = find_array(text, "connectivity", "<Lines>");
  const ArrayText line_offsets = find_array(text, "offsets", "<Lines>");
  EXPECT_TRUE(has_attribute(line_offsets.attributes, "type", "Int64"));
  EXPECT_EQ(parse_integers(line_conn.body), (std::vector<long long>{0, 1, 2, 3, 4}));
  EXPECT_EQ(parse_integers(line_offsets.body), (std::vector<long long>{3, 5}));

  EXPECT_EQ(files_in_dir(), std::vector<std::string>{"step.vtp"});
}

TEST_F(VtkWriterTest, ArraysHaveNamesTypesAndComponents) {
  const fs::path path = dir_ / "step.vtp";
  write_vtp(path.string(), sample());
  const std::string text = read_text(path);

  const ArrayText points = find_array(text, "Points", "<Points>");
  EXPECT_TRUE(has_attribute(points.attributes, "type", "Float64"));
  EXPECT_TRUE(has_attribute(points.attributes, "NumberOfComponents", "3"));
  EXPECT_TRUE(has_attribute(points.attributes, "format", "ascii"));

  const ArrayText velocity = find_array(text, "velocity", "<PointData>");
  EXPECT_TRUE(has_attribute(velocity.attributes, "type", "Float64"));
  EXPECT_TRUE(has_attribute(velocity.attributes, "NumberOfComponents", "3"));
  EXPECT_EQ(parse_doubles(velocity.body).size(), 18u);

  const ArrayText temperature = find_array(text, "temperature", "<PointData>");
  EXPECT_TRUE(has_attribute(temperature.attributes, "NumberOfComponents", "1"));

  const ArrayText director = find_array(text, "director", "<CellData>");
  EXPECT_TRUE(has_attribute(director.attributes, "type", "Float64"));
  EXPECT_TRUE(has_attribute(director.attributes, "NumberOfComponents", "2"));
  EXPECT_EQ(parse_doubles(director.body), (std::vector<double>{1, 0, 0, 1, 0.6, 0.8}));

  const ArrayText fibre_id = find_array(text, "fibre_id", "<CellData>");
  EXPECT_TRUE(has_attribute(fibre_id.attributes, "type", "Int32"));
  EXPECT_EQ(parse_integers(fibre_id.body), (std::vector<long long>{-1, 0, 1}));

  // Point and cell arrays sit inside their own sections.
  const std::size_t cell_start = text.find("<CellData>");
  EXPECT_LT(text.find("Name=\"temperature\""), cell_start);
  EXPECT_GT(text.find("Name=\"tension\""), cell_start);
  EXPECT_LT(text.find("Name=\"tension\""), text.find("</CellData>"));
}

TEST_F(VtkWriterTest, ValuesRoundTripExactly) {
  const PolyData data = sample();
  const fs::path path = dir_ / "step.vtp";
  write_vtp(path.string(), data);
  const std::string text = read_text(path);

  const std::vector<double> points = parse_doubles(find_array(text, "Points").body);
  ASSERT_EQ(points.size(), 3 * data.points.size());
  for (std::size_t p = 0; p < data.points.size(); ++p) {
    for (int k = 0; k < 3; ++k) {
      // Bit patterns, so that -0.0 and the last ulp are both checked.
      EXPECT_EQ(std::bit_cast<std::uint64_t>(points[3 * p + static_cast<std::size_t>(k)]),
                std::bit_cast<std::uint64_t>(data.points[p][k]))
          << "point " << p << " component " << k;
    }
  }
  EXPECT_EQ(parse_doubles(find_array(text, "temperature").body), data.point_data[1].values);
  EXPECT_EQ(parse_doubles(find_array(text, "tension").body), data.cell_data[0].values);
}

TEST_F(VtkWriterTest, OutputIsWellFormedXml) {
  if (!python_available()) {
    GTEST_SKIP() << "python3 not available";
  }
  const fs::path path = dir_ / "step.vtp";
  write_vtp(path.string(), sample());
  EXPECT_TRUE(well_formed_xml(path));
}

TEST_F(VtkWriterTest, NamesAreXmlEscaped) {
  PolyData data;
  data.points = {{0, 0, 0}};
  data.vertices = {0};
  data.cell_data.push_back({"a<b & \"c\"", 1, {1.0}});
  const fs::path path = dir_ / "escaped.vtp";
  write_vtp(path.string(), data);
  const std::string text = read_text(path);
  EXPECT_NE(text.find("Name=\"a&lt;b &amp; &quot;c&quot;\""), std::string::npos);
  if (python_available()) {
    EXPECT_TRUE(well_formed_xml(path));
  }
}

TEST_F(VtkWriterTest, PointDataSizeMismatchThrowsAndWritesNothing) {
  PolyData data = sample();
  data.point_data[0].values.pop_back();
  const fs::path path = dir_ / "bad.vtp";
  try {
    write_vtp(path.string(), data);
    FAIL() << "expected std::runtime_error";
  } catch (const std::runtime_error& error) {
    const std::string message = error.what();
    EXPECT_NE(message.find("velocity"), std::string::npos) << message;
    EXPECT_NE(message.find("17"), std::string::npos) << message;
    EXPECT_NE(message.find("18"), std::string::npos) << message;
  }
  EXPECT_TRUE(files_in_dir().empty());
}

TEST_F(VtkWriterTest, CellDataMustHaveOneTuplePerCell) {
  const fs::path path = dir_ / "bad.vtp";
  {
    PolyData data = sample();
    data.cell_data[1].values.resize(4); // two tuples for three cells
    EXPECT_THROW(write_vtp(path.string(), data), std::runtime_error);
  }
  {
    PolyData data = sample();
    data.cell_int_data[0].values.push_back(2);
    try {
      write_vtp(path.string(), data);
      FAIL() << "expected std::runtime_error";
    } catch (const std::runtime_error& error) {
      const std::string message = error.what();
      EXPECT_NE(message.find("fibre_id"), std::string::npos) << message;
      EXPECT_NE(message.find("4 values, expected 3"), std::string::npos) << message;
    }
  }
  EXPECT_TRUE(files_in_dir().empty());
}

TEST_F(VtkWriterTest, InvalidInputLeavesEarlierFileUntouched) {
  const fs::path path = dir_ / "step.vtp";
  write_vtp(path.string(), sample());
  const std::string before = read_text(path);

  PolyData bad_index = sample();
  bad_index.polylines[1].push_back(6);
  EXPECT_THROW(write_vtp(path.string(), bad_index), std::runtime_error);
  PolyData negative_vertex = sample();
  negative_vertex.vertices[0] = -1;
  EXPECT_THROW(write_vtp(path.string(), negative_vertex), std::runtime_error);
  PolyData bad_components = sample();
  bad_components.point_data[1].components = 0;
  EXPECT_THROW(write_vtp(path.string(), bad_components), std::runtime_error);
  PolyData not_finite = sample();
  not_finite.cell_data[0].values[1] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(write_vtp(path.string(), not_finite), std::runtime_error);

  EXPECT_EQ(read_text(path), before);
  EXPECT_EQ(files_in_dir(), std::vector<std::string>{"step.vtp"});
}

TEST_F(VtkWriterTest, OverwritesExistingFile) {
  const fs::path path = dir_ / "step.vtp";
  write_vtp(path.string(), sample());
  PolyData smaller;
  smaller.points = {{1, 2, 3}};
  smaller.vertices = {0};
  write_vtp(path.string(), smaller);
  EXPECT_NE(read_text(path).find("NumberOfPoints=\"1\""), std::string::npos);
  EXPECT_EQ(files_in_dir(), std::vector<std::string>{"step.vtp"});
}

TEST_F(VtkWriterTest, UnwritablePathThrowsNamingIt) {
  const fs::path path = dir_ / "missing_folder" / "step.vtp";
  try {
    write_vtp(path.string(), sample());
    FAIL() << "expected std::runtime_error";
  } catch (const std::runtime_error& error) {
    EXPECT_NE(std::string(error.what()).find(path.string()), std::string::npos) << error.what();
  }
  EXPECT_TRUE(files_in_dir().empty());
}

TEST_F(VtkWriterTest, EmptyDataSetIsValid) {
  const fs::path path = dir_ / "empty.vtp";
  write_vtp(path.string(), PolyData{});
  const std::string text = read_text(path);
  EXPECT_NE(text.find("<Piece NumberOfPoints=\"0\" NumberOfVerts=\"0\" NumberOfLines=\"0\""),
            std::string::npos);
  for (const std::string tag :
       {"VTKFile", "PolyData", "Piece", "PointData", "CellData", "Points", "Verts", "Lines"}) {
    EXPECT_EQ(count_of(text, "<" + tag + ">") + count_of(text, "<" + tag + " "), 1u) << tag;
    EXPECT_EQ(count_of(text, "</" + tag + ">"), 1u) << tag;
  }
  EXPECT_TRUE(parse_doubles(find_array(text, "Points").body).empty());
  if (python_available()) {
    EXPECT_TRUE(well_formed_xml(path));
  }
}

TEST_F(VtkWriterTest, LargeDataSet) {
  PolyData data;
  constexpr int kPoints = 100000;
  constexpr int kPerLine = 100;
  data.points.reserve(kPoints);
  DataArray radius{"radius", 1, {}};
  for (int i = 0; i < kPoints; ++i) {
    data.points.emplace_back(0.001 * i, std::sin(i), std::cos(i));
    radius.values.push_back(1e-3 * (1 + i % 7));
  }
  for (int start = 0; start < kPoints; start += kPerLine) {
    std::vector<int> line(kPerLine);
    for (int k = 0; k < kPerLine; ++k) {
      line[static_cast<std::size_t>(k)] = start + k;
    }
    data.polylines.push_back(std::move(line));
  }
  data.point_data.push_back(std::move(radius));
  const fs::path path = dir_ / "large.vtp";
  write_vtp(path.string(), data);
  const std::string text = read_text(path);
  const std::vector<long long> offsets =
      parse_integers(find_array(text, "offsets", "<Lines>").body);
  ASSERT_EQ(offsets.size(), static_cast<std::size_t>(kPoints / kPerLine));
  EXPECT_EQ(offsets.back(), kPoints);
  EXPECT_EQ(parse_doubles(find_array(text, "Points").body).size(), 3u * kPoints);
}

TEST_F(VtkWriterTest, PvdListsEntriesInOrder) {
  PvdCollection pvd((dir_ / "run.pvd").string());
  EXPECT_EQ(pvd.path(), (dir_ / "run.pvd").string());
  pvd.add(0.0, "vtk/step_000000.vtp");
  pvd.add(0.1, "vtk/step_000001.vtp");
  pvd.add(1.0 / 3.0, "vtk/step_000002.vtp");
  pvd.write();
  const std::string text = read_text(dir_ / "run.pvd");

  EXPECT_NE(text.find("<VTKFile type=\"Collection\" version=\"0.1\">"), std::string::npos);
  EXPECT_EQ(count_of(text, "<DataSet "), 3u);
  const std::size_t first = text.find("file=\"vtk/step_000000.vtp\"");
  const std::size_t second = text.find("file=\"vtk/step_000001.vtp\"");
  const std::size_t third = text.find("file=\"vtk/step_000002.vtp\"");
  ASSERT_NE(first, std::string::npos);
  ASSERT_NE(second, std::string::npos);
  ASSERT_NE(third, std::string::npos);
  EXPECT_LT(first, second);
  EXPECT_LT(second, third);
  EXPECT_NE(text.find("<DataSet timestep=\"0.1\" group=\"\" part=\"0\" "
                      "file=\"vtk/step_000001.vtp\"/>"),
            std::string::npos);

  // The third timestep must read back as exactly 1/3.
  const std::size_t at = text.rfind("timestep=\"", third) + 10;
  const std::size_t end = text.find('"', at);
  EXPECT_EQ(parse_doubles(text.substr(at, end - at)), std::vector<double>{1.0 / 3.0});
  EXPECT_EQ(files_in_dir(), std::vector<std::string>{"run.pvd"});
}

TEST_F(VtkWriterTest, PvdRewriteAfterAddingEntry) {
  PvdCollection pvd((dir_ / "run.pvd").string());
  pvd.write();
  EXPECT_EQ(count_of(read_text(dir_ / "run.pvd"), "<DataSet "), 0u);
  pvd.add(0.0, "a.vtp");
  pvd.write();
  EXPECT_EQ(count_of(read_text(dir_ / "run.pvd"), "<DataSet "), 1u);
  pvd.add(0.5, "b.vtp");
  pvd.write();
  const std::string text = read_text(dir_ / "run.pvd");
  EXPECT_EQ(count_of(text, "<DataSet "), 2u);
  EXPECT_LT(text.find("file=\"a.vtp\""), text.find("file=\"b.vtp\""));
  EXPECT_EQ(count_of(text, "</VTKFile>"), 1u);
  EXPECT_EQ(files_in_dir(), std::vector<std::string>{"run.pvd"});
  if (python_available()) {
    EXPECT_TRUE(well_formed_xml(dir_ / "run.pvd"));
  }
}

TEST_F(VtkWriterTest, PvdRejectsNonFiniteTimeAndBadPath) {
  PvdCollection pvd((dir_ / "no_such_folder" / "run.pvd").string());
  EXPECT_THROW(pvd.add(std::numeric_limits<double>::infinity(), "a.vtp"), std::runtime_error);
  pvd.add(0.0, "a.vtp");
  EXPECT_THROW(pvd.write(), std::runtime_error);
  EXPECT_TRUE(files_in_dir().empty());
}

} // namespace
