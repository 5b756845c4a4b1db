// Checkpoint files: bitwise round trips, atomic writes, bad files, the series in a folder.
#include <gtest/gtest.h>

#include <hdf5.h>

#include <unistd.h>

#include <bit>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <limits>
#include <random>

#include "entangle/core/error.hpp"
#include "entangle/io/checkpoint.hpp"

namespace entangle::io {
namespace {

namespace fs = std::filesystem;

/// A fresh folder per test, removed afterwards.
class CheckpointTest : public ::testing::Test {
protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           ("entangle_checkpoint_" + std::string(info->name()) + "_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    // Every HDF5 object was closed, on the error paths too.
    EXPECT_EQ(H5Fget_obj_count(H5F_OBJ_ALL, H5F_OBJ_ALL), 0);
    std::error_code ec;
    fs::permissions(dir_, fs::perms::owner_all, fs::perm_options::add, ec);
    for (const auto& entry : fs::recursive_directory_iterator(dir_, ec))
      if (entry.is_directory(ec))
        fs::permissions(entry.path(), fs::perms::owner_all, fs::perm_options::add, ec);
    fs::remove_all(dir_, ec);
  }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }

  fs::path dir_;
};

std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void write_bytes(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << bytes;
}

std::string input_error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  } catch (const std::exception& e) {
    return std::string("not an InputError: ") + e.what();
  }
  return "no error";
}

bool same_bits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() &&
         (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0);
}

/// `n` doubles with random bit patterns (every exponent, so denormals and huge values too),
/// NaNs excepted.
std::vector<double> random_doubles(std::size_t n, std::uint64_t seed) {
  std::mt19937_64 random(seed);
  std::vector<double> values;
  values.reserve(n);
  while (values.size() < n) {
    const double x = std::bit_cast<double>(random());
    if (!std::isnan(x)) values.push_back(x);
  }
  return values;
}

Checkpoint small_checkpoint() {
  Checkpoint c;
  c.reals["state"] = {1.0, -2.5, 3.0};
  c.integers["states"] = {0, 1, 2};
  c.scalars["load_factor"] = 0.25;
  c.texts["version"] = "0.1.0";
  return c;
}

TEST_F(CheckpointTest, RealsRoundTripBitwise) {
  Checkpoint c;
  const double denormal_min = std::numeric_limits<double>::denorm_min();
  c.reals["special"] = {0.0,
                        -0.0,
                        denormal_min,
                        -denormal_min,
                        std::numeric_limits<double>::min() / 3.0,
                        std::numeric_limits<double>::min(),
                        std::numeric_limits<double>::max(),
                        -std::numeric_limits<double>::max(),
                        std::numeric_limits<double>::infinity(),
                        -std::numeric_limits<double>::infinity(),
                        std::numeric_limits<double>::epsilon(),
                        1.0 / 3.0};
  c.reals["nan_payloads"] = {std::bit_cast<double>(std::uint64_t{0x7ff8000000000001}),
                             std::bit_cast<double>(std::uint64_t{0xfff4000000abcdef})};
  c.reals["random"] = random_doubles(1000, 1);
  c.reals["large"] = random_doubles(1'000'000, 2);
  c.reals["empty"] = {};

  const std::string file = path("reals.h5");
  const auto t0 = std::chrono::steady_clock::now();
  write_checkpoint(file, c);
  const auto t1 = std::chrono::steady_clock::now();
  const Checkpoint r = read_checkpoint(file);
  const auto t2 = std::chrono::steady_clock::now();
  std::cout << "checkpoint with 1e6 + 1e3 doubles (" << fs::file_size(file) << " bytes): write "
            << std::chrono::duration<double, std::milli>(t1 - t0).count() << " ms, read "
            << std::chrono::duration<double, std::milli>(t2 - t1).count() << " ms\n";

  ASSERT_EQ(r.reals.size(), c.reals.size());
  for (const auto& [name, values] : c.reals) {
    ASSERT_TRUE(r.reals.count(name)) << name;
    EXPECT_TRUE(same_bits(r.reals.at(name), values)) << name;
  }
  EXPECT_TRUE(std::signbit(r.real_array("special")[1]));
  EXPECT_TRUE(r.real_array("empty").empty());
  EXPECT_EQ(r.source, file);
  EXPECT_TRUE(r.integers.empty() && r.scalars.empty() && r.texts.empty());
}

TEST_F(CheckpointTest, IntegersAndScalarsRoundTrip) {
  Checkpoint c;
  c.integers["extremes"] = {0, -1, 1, std::numeric_limits<std::int64_t>::min(),
                            std::numeric_limits<std::int64_t>::max()};
  c.integers["empty"] = {};
  std::vector<std::int64_t> many(100'000);
  for (std::size_t i = 0; i < many.size(); ++i) many[i] = static_cast<std::int64_t>(i * i) - 12345;
  c.integers["many"] = many;
  c.scalars["load_factor"] = 0.1 + 0.2;
  c.scalars["negative_zero"] = -0.0;
  c.scalars["denormal"] = std::numeric_limits<double>::denorm_min();
  c.scalars["infinity"] = std::numeric_limits<double>::infinity();

  const std::string file = path("integers.h5");
  write_checkpoint(file, c);
  const Checkpoint r = read_checkpoint(file);
  EXPECT_EQ(r.integers, c.integers);
  ASSERT_EQ(r.scalars.size(), c.scalars.size());
  for (const auto& [name, value] : c.scalars)
    EXPECT_EQ(std::bit_cast<std::uint64_t>(r.scalar(name)), std::bit_cast<std::uint64_t>(value))
        << name;
}

TEST_F(CheckpointTest, TextsRoundTripByteForByte) {
  Checkpoint c;
  std::string history = "increment,load_factor,energy,note\n";
  for (int i = 0; history.size() < 5'000'000; ++i)
    history += std::to_string(i) + "," + std::to_string(i * 1e-3) +
               ",1.2345678901234567e-05,\"µm → ε, ünïcødé 繊維 🧶\"\n";
  c.texts["history_csv"] = history;
  c.texts["case_yaml"] = "sample:\n  box: [1, 1, 1]\r\n\ttabs and CRLF\n";
  c.texts["empty"] = "";
  c.texts["nul_inside_and_at_end"] = std::string("a\0b\0", 4);
  c.texts["one_nul"] = std::string(1, '\0');
  c.texts["trailing_spaces"] = "text   ";
  c.texts["名前"] = "UTF-8 names work too";

  const std::string file = path("texts.h5");
  write_checkpoint(file, c);
  const Checkpoint r = read_checkpoint(file);
  ASSERT_EQ(r.texts.size(), c.texts.size());
  for (const auto& [name, value] : c.texts) {
    ASSERT_TRUE(r.texts.count(name)) << name;
    EXPECT_TRUE(r.texts.at(name) == value)
        << name << ": " << r.texts.at(name).size() << " bytes, " << value.size() << " written";
  }
}

TEST_F(CheckpointTest, AnEmptyCheckpointRoundTrips) {
  const std::string file = path("empty.h5");
  write_checkpoint(file, Checkpoint{});
  const Checkpoint r = read_checkpoint(file);
  EXPECT_TRUE(r.reals.empty() && r.integers.empty() && r.scalars.empty() && r.texts.empty());
}

TEST_F(CheckpointTest, TheFileHasTheDocumentedLayout) {
  const std::string file = path("layout.h5");
  write_checkpoint(file, small_checkpoint());
  const hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  EXPECT_GT(H5Aexists(f, "format"), 0);
  EXPECT_GT(H5Aexists(f, "format_version"), 0);
  for (const char* object :
       {"/reals/state", "/integers/states", "/scalars/load_factor", "/texts/version"})
    EXPECT_GT(H5Lexists(f, object, H5P_DEFAULT), 0) << object;
  const hid_t d = H5Dopen2(f, "/reals/state", H5P_DEFAULT);
  const hid_t t = H5Dget_type(d);
  EXPECT_GT(H5Tequal(t, H5T_IEEE_F64LE), 0);
  H5Tclose(t);
  H5Dclose(d);
  H5Fclose(f);
}

TEST_F(CheckpointTest, AtomicWriteLeavesNoTemporaryAndReplacesTheOldFile) {
  const std::string file = path("c.h5");
  write_checkpoint(file, small_checkpoint());
  Checkpoint second = small_checkpoint();
  second.scalars["load_factor"] = 0.5;
  write_checkpoint(file, second);
  EXPECT_FALSE(fs::exists(file + ".tmp"));
  EXPECT_EQ(read_checkpoint(file).scalar("load_factor"), 0.5);
  // A leftover temporary from a killed run is overwritten, then renamed away.
  write_bytes(file + ".tmp", "half a checkpoint");
  write_checkpoint(file, small_checkpoint());
  EXPECT_FALSE(fs::exists(file + ".tmp"));
  EXPECT_EQ(read_checkpoint(file).scalar("load_factor"), 0.25);
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(dir_))
    names.push_back(entry.path().filename().string());
  EXPECT_EQ(names, std::vector<std::string>{"c.h5"});
}

std::string runtime_error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "no error";
}

TEST_F(CheckpointTest, AFailedWriteThrowsAndLeavesTheOldFileIntact) {
  // Into a folder that does not exist.
  const std::string missing = path("no_such_folder/c.h5");
  std::string message = runtime_error_of([&] { write_checkpoint(missing, small_checkpoint()); });
  EXPECT_NE(message.find(missing), std::string::npos) << message;
  EXPECT_NE(message.find("No such file or directory"), std::string::npos) << message;
  EXPECT_FALSE(fs::exists(path("no_such_folder")));

  // Into a "folder" that is a file.
  write_bytes(path("plain_file"), "x");
  message = runtime_error_of([&] { write_checkpoint(path("plain_file/c.h5"), {}); });
  EXPECT_NE(message.find("plain_file/c.h5"), std::string::npos) << message;

  // Over a non-empty folder: written, then the rename fails; the temporary is removed.
  fs::create_directories(path("a_folder/inside"));
  message = runtime_error_of([&] { write_checkpoint(path("a_folder"), small_checkpoint()); });
  EXPECT_NE(message.find("a_folder"), std::string::npos) << message;
  EXPECT_FALSE(fs::exists(path("a_folder.tmp")));
  EXPECT_TRUE(fs::exists(path("a_folder/inside")));

  // A bad name: nothing written.
  const std::string file = path("c.h5");
  write_checkpoint(file, small_checkpoint());
  const std::string before = read_bytes(file);
  Checkpoint bad = small_checkpoint();
  bad.reals["a/b"] = {1.0};
  message = runtime_error_of([&] { write_checkpoint(file, bad); });
  EXPECT_NE(message.find("'a/b'"), std::string::npos) << message;
  EXPECT_EQ(read_bytes(file), before);
  EXPECT_FALSE(fs::exists(file + ".tmp"));

  // Into a read-only folder (root may write anywhere: then only the old file is checked).
  const fs::path locked = dir_ / "locked";
  fs::create_directories(locked);
  const std::string old = (locked / "c.h5").string();
  write_checkpoint(old, small_checkpoint());
  const std::string old_bytes = read_bytes(old);
  fs::permissions(locked, fs::perms::owner_read | fs::perms::owner_exec);
  const bool writable = ::access(locked.c_str(), W_OK) == 0;
  Checkpoint other = small_checkpoint();
  other.scalars["load_factor"] = 9.0;
  if (!writable) {
    message = runtime_error_of([&] { write_checkpoint(old, other); });
    EXPECT_NE(message.find(old), std::string::npos) << message;
    EXPECT_EQ(read_bytes(old), old_bytes);
    EXPECT_FALSE(fs::exists(old + ".tmp"));
    EXPECT_EQ(read_checkpoint(old).scalar("load_factor"), 0.25);
  } else {
    std::cout << "running as root: the read-only folder is not checked\n";
  }
  fs::permissions(locked, fs::perms::owner_all);
}

TEST_F(CheckpointTest, BadFilesThrowInputErrorsNamingTheFile) {
  const std::string missing = path("missing.h5");
  std::string message = input_error_of([&] { read_checkpoint(missing); });
  EXPECT_NE(message.find(missing), std::string::npos) << message;
  EXPECT_NE(message.find("cannot open"), std::string::npos) << message;

  const std::string text = path("history.csv");
  write_bytes(text, "increment,load_factor\n1,0.1\n");
  message = input_error_of([&] { read_checkpoint(text); });
  EXPECT_NE(message.find(text), std::string::npos) << message;
  EXPECT_NE(message.find("not an HDF5 file"), std::string::npos) << message;

  const std::string empty = path("empty.h5");
  write_bytes(empty, "");
  message = input_error_of([&] { read_checkpoint(empty); });
  EXPECT_NE(message.find("not an HDF5 file"), std::string::npos) << message;

  // An HDF5 file from elsewhere: no format attribute.
  const std::string foreign = path("foreign.h5");
  {
    const hid_t f = H5Fcreate(foreign.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    ASSERT_GE(f, 0);
    H5Fclose(f);
  }
  message = input_error_of([&] { read_checkpoint(foreign); });
  EXPECT_NE(message.find(foreign), std::string::npos) << message;
  EXPECT_NE(message.find("not an entangle checkpoint"), std::string::npos) << message;
  EXPECT_NE(message.find("format"), std::string::npos) << message;

  // A checkpoint cut short (a disk full, a copy stopped halfway).
  const std::string whole = path("whole.h5");
  Checkpoint c = small_checkpoint();
  c.reals["large"] = random_doubles(10000, 3);
  write_checkpoint(whole, c);
  const std::string bytes = read_bytes(whole);
  for (std::size_t keep : {bytes.size() / 2, std::size_t{4000}, std::size_t{1000}}) {
    const std::string cut = path("cut.h5");
    write_bytes(cut, bytes.substr(0, keep));
    message = input_error_of([&] { read_checkpoint(cut); });
    EXPECT_EQ(message.rfind(cut, 0), 0u) << keep << ": " << message;
  }
}

TEST_F(CheckpointTest, DamagedFilesNeverCrash) {
  // Every 4 bytes of a small checkpoint overwritten in turn: the read either succeeds (HDF5
  // checksums its metadata, not the raw data) or throws an InputError naming the file.
  const std::string whole = path("whole.h5");
  Checkpoint c = small_checkpoint();
  c.reals["empty"] = {};
  c.texts["empty"] = "";
  write_checkpoint(whole, c);
  const std::string bytes = read_bytes(whole);
  int errors = 0;
  for (std::size_t at = 0; at < bytes.size(); at += 4) {
    // A new file each time: truncating one would make ext4 flush it to disk (slow).
    const std::string bad = path("bad_" + std::to_string(at) + ".h5");
    std::string damaged = bytes;
    for (std::size_t i = at; i < std::min(at + 4, damaged.size()); ++i)
      damaged[i] = static_cast<char>(~damaged[i]);
    write_bytes(bad, damaged);
    const std::string message = input_error_of([&] { read_checkpoint(bad); });
    if (message != "no error") {
      ++errors;
      EXPECT_EQ(message.rfind(bad + ": ", 0), 0u) << at << ": " << message;
    }
    fs::remove(bad);
  }
  EXPECT_GT(errors, 0);
}

/// A checkpoint, then `edit` on the open HDF5 file.
std::string edited_checkpoint(const std::string& file, const std::function<void(hid_t)>& edit) {
  write_checkpoint(file, small_checkpoint());
  const hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  edit(f);
  H5Fclose(f);
  return input_error_of([&] { read_checkpoint(file); });
}

TEST_F(CheckpointTest, BadContentIsNamed) {
  const std::string file = path("c.h5");
  std::string message =
      edited_checkpoint(file, [](hid_t f) { H5Ldelete(f, "/texts", H5P_DEFAULT); });
  EXPECT_NE(message.find("no group /texts"), std::string::npos) << message;

  message = edited_checkpoint(file, [](hid_t f) {
    const hid_t space = H5Screate(H5S_SCALAR);
    const hid_t d =
        H5Dcreate2(f, "/reals/count", H5T_STD_I32LE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    H5Dclose(d);
    H5Sclose(space);
  });
  EXPECT_NE(message.find(file), std::string::npos) << message;
  EXPECT_NE(message.find("/reals/count is not an array of reals"), std::string::npos) << message;

  message = edited_checkpoint(file, [](hid_t f) {
    const hsize_t dims[2] = {2, 3};
    const hid_t space = H5Screate_simple(2, dims, nullptr);
    const hid_t d = H5Dcreate2(f, "/reals/matrix", H5T_IEEE_F64LE, space, H5P_DEFAULT, H5P_DEFAULT,
                               H5P_DEFAULT);
    H5Dclose(d);
    H5Sclose(space);
  });
  EXPECT_NE(message.find("/reals/matrix is not a 1-D array"), std::string::npos) << message;

  message = edited_checkpoint(file, [](hid_t f) {
    const hid_t g = H5Gcreate2(f, "/scalars/sub", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    H5Gclose(g);
  });
  EXPECT_NE(message.find("/scalars/sub is not a dataset"), std::string::npos) << message;

  message = edited_checkpoint(file, [](hid_t f) {
    const hsize_t dims[1] = {2};
    const hid_t space = H5Screate_simple(1, dims, nullptr);
    const hid_t d =
        H5Dcreate2(f, "/scalars/two", H5T_IEEE_F64LE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    H5Dclose(d);
    H5Sclose(space);
  });
  EXPECT_NE(message.find("/scalars/two is not one real"), std::string::npos) << message;

  message = edited_checkpoint(file, [](hid_t f) {
    const hid_t space = H5Screate(H5S_SCALAR);
    const hid_t d = H5Dcreate2(f, "/texts/number", H5T_IEEE_F64LE, space, H5P_DEFAULT, H5P_DEFAULT,
                               H5P_DEFAULT);
    H5Dclose(d);
    H5Sclose(space);
  });
  EXPECT_NE(message.find("/texts/number is not a string"), std::string::npos) << message;

  message = edited_checkpoint(file, [](hid_t f) {
    H5Adelete(f, "format_version");
    const hid_t space = H5Screate(H5S_SCALAR);
    const hid_t a = H5Acreate2(f, "format_version", H5T_STD_I64LE, space, H5P_DEFAULT, H5P_DEFAULT);
    const std::int64_t two = 2;
    H5Awrite(a, H5T_NATIVE_INT64, &two);
    H5Aclose(a);
    H5Sclose(space);
  });
  EXPECT_NE(message.find("format_version 2"), std::string::npos) << message;
}

TEST_F(CheckpointTest, VariableLengthTextsFromOtherWritersAreRead) {
  const std::string file = path("c.h5");
  const std::string message = edited_checkpoint(file, [](hid_t f) {
    const hid_t type = H5Tcopy(H5T_C_S1);
    H5Tset_size(type, H5T_VARIABLE);
    const hid_t space = H5Screate(H5S_SCALAR);
    const hid_t d =
        H5Dcreate2(f, "/texts/note", type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    const char* value = "written by h5py\nline 2";
    H5Dwrite(d, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, &value);
    H5Dclose(d);
    H5Sclose(space);
    H5Tclose(type);
  });
  EXPECT_EQ(message, "no error");
  EXPECT_EQ(read_checkpoint(file).text("note"), "written by h5py\nline 2");
}

TEST_F(CheckpointTest, MissingEntriesThrowInputErrorsNamingTheFile) {
  const std::string file = path("c.h5");
  write_checkpoint(file, small_checkpoint());
  const Checkpoint r = read_checkpoint(file);
  EXPECT_EQ(r.real_array("state").size(), 3u);
  EXPECT_EQ(r.integer_array("states")[2], 2);
  EXPECT_EQ(r.text("version"), "0.1.0");
  const std::string message = input_error_of([&] { (void)r.real_array("increment_start"); });
  EXPECT_EQ(message, file + ": no real array 'increment_start'");
  EXPECT_EQ(input_error_of([&] { (void)small_checkpoint().scalar("time"); }),
            "checkpoint: no scalar 'time'");
}

TEST_F(CheckpointTest, SeriesKeepsTheNewestFiles) {
  const CheckpointSeries series(path("checkpoints"), 3);
  EXPECT_EQ(series.latest(), "");
  EXPECT_TRUE(series.list().empty());
  for (int increment = 1; increment <= 6; ++increment) {
    Checkpoint c = small_checkpoint();
    c.scalars["increment"] = increment;
    EXPECT_EQ(series.save(increment * 10, c),
              path("checkpoints/" + CheckpointSeries::file_name(increment * 10)));
  }
  const std::vector<std::string> expected = {path("checkpoints/checkpoint_000040.h5"),
                                             path("checkpoints/checkpoint_000050.h5"),
                                             path("checkpoints/checkpoint_000060.h5")};
  EXPECT_EQ(series.list(), expected);
  EXPECT_EQ(series.latest(), expected.back());
  EXPECT_EQ(read_checkpoint(series.latest()).scalar("increment"), 6.0);

  // A run killed while writing 99 leaves a temporary; other names are not checkpoints.
  write_bytes(path("checkpoints/checkpoint_000099.h5.tmp"), "half");
  write_bytes(path("checkpoints/checkpoint_99.h5"), "not six digits");
  write_bytes(path("checkpoints/checkpoint_00009x.h5"), "not a number");
  fs::create_directories(path("checkpoints/checkpoint_000200.h5"));
  EXPECT_EQ(series.latest(), expected.back());
  EXPECT_EQ(series.list(), expected);

  // Saving again keeps 3; the stray files stay untouched.
  series.save(70, small_checkpoint());
  EXPECT_EQ(series.list().size(), 3u);
  EXPECT_EQ(series.list().front(), expected[1]);
  EXPECT_TRUE(fs::exists(path("checkpoints/checkpoint_000099.h5.tmp")));
}

TEST_F(CheckpointTest, SeriesOrdersByNumberBeyondSixDigits) {
  const CheckpointSeries series(path("s"), 1);
  EXPECT_EQ(CheckpointSeries::file_name(7), "checkpoint_000007.h5");
  EXPECT_EQ(CheckpointSeries::file_name(1234567), "checkpoint_1234567.h5");
  series.save(999999, small_checkpoint());
  series.save(1000000, small_checkpoint());
  EXPECT_EQ(series.list(), std::vector<std::string>{path("s/checkpoint_1000000.h5")});
  EXPECT_THROW(CheckpointSeries(path("s"), 0), std::invalid_argument);
  EXPECT_THROW(series.save(-1, small_checkpoint()), std::invalid_argument);
}

TEST_F(CheckpointTest, SeriesKeepsFilesNumberedAboveASaveAfterARestart) {
  const CheckpointSeries series(path("s"), 2);
  for (int increment : {10, 11, 12}) series.save(increment, small_checkpoint());
  series.save(11, small_checkpoint()); // restarted from 10: 11 is replaced, 12 is still newest
  EXPECT_EQ(series.list(), (std::vector<std::string>{path("s/checkpoint_000011.h5"),
                                                     path("s/checkpoint_000012.h5")}));
}

} // namespace
} // namespace entangle::io
