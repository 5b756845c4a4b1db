#include "entangle/io/checkpoint.hpp"

#include <hdf5.h>

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <new>
#include <stdexcept>
#include <utility>

#include "entangle/core/error.hpp"

namespace entangle::io {

namespace {

namespace fs = std::filesystem;

const char* const kFormat = "entangle-checkpoint";
constexpr std::int64_t kFormatVersion = 1;
const char* const kGroups[4] = {"reals", "integers", "scalars", "texts"};

/// HDF5's error stack for this thread in one line: the failing call's message and, when
/// different, the innermost one (which has the system's reason); then cleared.
std::string hdf5_reason() {
  struct Messages {
    std::string first, last;
  } messages;
  H5Ewalk2(
      H5E_DEFAULT, H5E_WALK_DOWNWARD,
      [](unsigned, const H5E_error2_t* error, void* data) -> herr_t {
        auto* m = static_cast<Messages*>(data);
        try {
          m->last = error->desc ? error->desc : "";
          if (m->first.empty()) m->first = m->last;
        } catch (...) {
          return -1;
        }
        return 0;
      },
      &messages);
  H5Eclear2(H5E_DEFAULT);
  if (messages.first.empty()) return "unknown HDF5 error";
  if (messages.last.empty() || messages.last == messages.first) return messages.first;
  return messages.first + " (" + messages.last + ")";
}

/// Turns HDF5's automatic printing of its error stack off, for good: every HDF5 error becomes
/// an exception here. (Restoring it after a call would let HDF5 1.10 print "infinite loop
/// closing library" at exit after a damaged file, whose failed read leaks HDF5's free lists.)
void silence_hdf5() {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
}

/// Thrown by the helpers below on an HDF5 failure; write_checkpoint and read_checkpoint turn
/// it into their own exception type with the file name.
struct Hdf5Failure : std::runtime_error {
  using std::runtime_error::runtime_error;
};

[[noreturn]] void fail(const std::string& what) {
  throw Hdf5Failure(what + ": " + hdf5_reason());
}

void check(herr_t status, const std::string& what) {
  if (status < 0) fail(what);
}

/// An owned HDF5 identifier, closed with the matching H5?close when it goes.
class Handle {
public:
  using Closer = herr_t (*)(hid_t);
  Handle() = default;
  /// Takes `id` (fails with `what` when it is negative).
  Handle(hid_t id, Closer closer, const std::string& what) : id_(id), closer_(closer) {
    if (id_ < 0) fail(what);
  }
  Handle(Handle&& other) noexcept
      : id_(std::exchange(other.id_, H5I_INVALID_HID)), closer_(other.closer_) {}
  Handle& operator=(Handle&& other) noexcept {
    if (this != &other) {
      reset();
      id_ = std::exchange(other.id_, H5I_INVALID_HID);
      closer_ = other.closer_;
    }
    return *this;
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  ~Handle() { reset(); }

  hid_t get() const { return id_; }

  /// Closes now and reports a failure (for the file, whose close writes what is left).
  void close(const std::string& what) {
    const herr_t status = closer_(std::exchange(id_, H5I_INVALID_HID));
    check(status, what);
  }

private:
  void reset() noexcept {
    if (id_ >= 0) closer_(id_);
    id_ = H5I_INVALID_HID;
  }
  hid_t id_ = H5I_INVALID_HID;
  Closer closer_ = nullptr;
};

Handle property_list(hid_t cls) {
  return Handle(H5Pcreate(cls), H5Pclose, "H5Pcreate");
}

Handle scalar_space() {
  return Handle(H5Screate(H5S_SCALAR), H5Sclose, "H5Screate");
}

Handle vector_space(std::size_t n) {
  const hsize_t dims[1] = {static_cast<hsize_t>(n)};
  return Handle(H5Screate_simple(1, dims, nullptr), H5Sclose, "H5Screate_simple");
}

/// A fixed-length UTF-8 string type of `size` (>= 1) bytes, padded with NULs.
Handle string_type(std::size_t size) {
  Handle type(H5Tcopy(H5T_C_S1), H5Tclose, "H5Tcopy");
  check(H5Tset_size(type.get(), size), "H5Tset_size");
  check(H5Tset_strpad(type.get(), H5T_STR_NULLPAD), "H5Tset_strpad");
  check(H5Tset_cset(type.get(), H5T_CSET_UTF8), "H5Tset_cset");
  return type;
}

// ---------------------------------------------------------------------------------------------
// Writing

void check_name(const std::string& group, const std::string& name) {
  if (name.empty() || name == "." || name.find('/') != std::string::npos ||
      name.find('\0') != std::string::npos)
    throw std::invalid_argument(group + " entry '" + name +
                                "': a name must be non-empty, not '.' and have no '/' or NUL");
}

class Writer {
public:
  explicit Writer(hid_t file) : file_(file), links_(property_list(H5P_LINK_CREATE)) {
    check(H5Pset_char_encoding(links_.get(), H5T_CSET_UTF8), "H5Pset_char_encoding");
  }

  Handle group(const char* name) {
    return Handle(H5Gcreate2(file_, name, links_.get(), H5P_DEFAULT, H5P_DEFAULT), H5Gclose,
                  std::string("creating group /") + name);
  }

  void dataset(hid_t group, const std::string& path, const std::string& name, hid_t file_type,
               hid_t memory_type, hid_t space, const void* data) {
    Handle set(
        H5Dcreate2(group, name.c_str(), file_type, space, links_.get(), H5P_DEFAULT, H5P_DEFAULT),
        H5Dclose, "creating " + path);
    if (data)
      check(H5Dwrite(set.get(), memory_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data),
            "writing " + path);
  }

  template <typename T>
  void vector(hid_t group, const std::string& path, const std::string& name,
              const std::vector<T>& values, hid_t file_type, hid_t memory_type) {
    Handle space = vector_space(values.size());
    dataset(group, path, name, file_type, memory_type, space.get(),
            values.empty() ? nullptr : values.data());
  }

  void text(hid_t group, const std::string& path, const std::string& name,
            const std::string& value) {
    // An empty text has no bytes to store: a null dataspace (a fixed string has >= 1 byte).
    Handle type = string_type(std::max<std::size_t>(value.size(), 1));
    Handle space =
        value.empty() ? Handle(H5Screate(H5S_NULL), H5Sclose, "H5Screate") : scalar_space();
    dataset(group, path, name, type.get(), type.get(), space.get(),
            value.empty() ? nullptr : value.data());
  }

  void string_attribute(const char* name, const std::string& value) {
    Handle type = string_type(value.size());
    Handle space = scalar_space();
    Handle attribute(H5Acreate2(file_, name, type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT),
                     H5Aclose, std::string("creating attribute ") + name);
    check(H5Awrite(attribute.get(), type.get(), value.data()),
          std::string("writing attribute ") + name);
  }

  void integer_attribute(const char* name, std::int64_t value) {
    Handle space = scalar_space();
    Handle attribute(H5Acreate2(file_, name, H5T_STD_I64LE, space.get(), H5P_DEFAULT, H5P_DEFAULT),
                     H5Aclose, std::string("creating attribute ") + name);
    check(H5Awrite(attribute.get(), H5T_NATIVE_INT64, &value),
          std::string("writing attribute ") + name);
  }

private:
  hid_t file_;
  Handle links_;
};

void write_hdf5(const std::string& file_name, const Checkpoint& c) {
  Handle access = property_list(H5P_FILE_ACCESS);
  // Files readable by HDF5 1.8 and later (whose groups record UTF-8 names); all objects
  // closed with the file; file locking, but not failing where the file system has none.
  check(H5Pset_libver_bounds(access.get(), H5F_LIBVER_V18, H5F_LIBVER_V18), "H5Pset_libver_bounds");
  check(H5Pset_fclose_degree(access.get(), H5F_CLOSE_STRONG), "H5Pset_fclose_degree");
#if H5_VERSION_GE(1, 10, 7)
  check(H5Pset_file_locking(access.get(), true, true), "H5Pset_file_locking");
#endif
  Handle file(H5Fcreate(file_name.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, access.get()), H5Fclose,
              "creating the file");
  {
    Writer w(file.get());
    w.string_attribute("format", kFormat);
    w.integer_attribute("format_version", kFormatVersion);

    Handle reals = w.group("reals");
    for (const auto& [name, values] : c.reals)
      w.vector(reals.get(), "/reals/" + name, name, values, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE);
    Handle integers = w.group("integers");
    for (const auto& [name, values] : c.integers)
      w.vector(integers.get(), "/integers/" + name, name, values, H5T_STD_I64LE, H5T_NATIVE_INT64);
    Handle scalars = w.group("scalars");
    Handle scalar = scalar_space();
    for (const auto& [name, value] : c.scalars)
      w.dataset(scalars.get(), "/scalars/" + name, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE,
                scalar.get(), &value);
    Handle texts = w.group("texts");
    for (const auto& [name, value] : c.texts) w.text(texts.get(), "/texts/" + name, name, value);
  }
  check(H5Fflush(file.get(), H5F_SCOPE_GLOBAL), "flushing the file");
  file.close("closing the file");
}

/// fsync of a file or folder, so that a rename after it cannot outlive its content in a crash.
void sync_path(const std::string& path, bool directory, bool required) {
  const int fd = ::open(path.c_str(), directory ? (O_RDONLY | O_DIRECTORY) : O_RDONLY);
  if (fd < 0) {
    if (required) throw std::runtime_error("cannot open " + path + ": " + std::strerror(errno));
    return;
  }
  const int status = ::fsync(fd);
  const int error = errno;
  ::close(fd);
  if (status != 0 && required)
    throw std::runtime_error("cannot sync " + path + ": " + std::strerror(error));
}

// ---------------------------------------------------------------------------------------------
// Reading

/// Thrown by the readers below for a file that is HDF5 but not a valid checkpoint.
struct BadContent : std::runtime_error {
  using std::runtime_error::runtime_error;
};

std::string read_string(hid_t object, hid_t type, hid_t space, bool attribute,
                        const std::string& what) {
  if (H5Tget_class(type) != H5T_STRING) throw BadContent(what + " is not a string");
  const H5S_class_t space_class = H5Sget_simple_extent_type(space);
  if (space_class == H5S_NULL) return "";
  if (H5Sget_simple_extent_npoints(space) != 1) throw BadContent(what + " is not one string");
  const htri_t variable = H5Tis_variable_str(type);
  if (variable < 0) fail("reading " + what);
  if (variable > 0) {
    Handle memory(H5Tcopy(H5T_C_S1), H5Tclose, "H5Tcopy");
    check(H5Tset_size(memory.get(), H5T_VARIABLE), "H5Tset_size");
    char* data = nullptr;
    check(attribute ? H5Aread(object, memory.get(), &data)
                    : H5Dread(object, memory.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, &data),
          "reading " + what);
    std::string value = data ? data : "";
    H5free_memory(data);
    return value;
  }
  const std::size_t size = H5Tget_size(type);
  if (size == 0) fail("reading " + what);
  std::string value(size, '\0');
  check(attribute ? H5Aread(object, type, value.data())
                  : H5Dread(object, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, value.data()),
        "reading " + what);
  // NUL-terminated strings (other writers) end at the first NUL; entangle's are padded
  // strings of exactly the text's length, kept whole.
  if (H5Tget_strpad(type) == H5T_STR_NULLTERM) value.resize(std::strlen(value.c_str()));
  return value;
}

std::string read_string_attribute(hid_t file, const char* name) {
  Handle attribute(H5Aopen(file, name, H5P_DEFAULT), H5Aclose,
                   std::string("opening attribute ") + name);
  Handle type(H5Aget_type(attribute.get()), H5Tclose, "H5Aget_type");
  Handle space(H5Aget_space(attribute.get()), H5Sclose, "H5Aget_space");
  return read_string(attribute.get(), type.get(), space.get(), true,
                     std::string("attribute '") + name + "'");
}

std::int64_t read_integer_attribute(hid_t file, const char* name) {
  const std::string what = std::string("attribute '") + name + "'";
  Handle attribute(H5Aopen(file, name, H5P_DEFAULT), H5Aclose, "opening " + what);
  Handle type(H5Aget_type(attribute.get()), H5Tclose, "H5Aget_type");
  Handle space(H5Aget_space(attribute.get()), H5Sclose, "H5Aget_space");
  if (H5Tget_class(type.get()) != H5T_INTEGER || H5Sget_simple_extent_npoints(space.get()) != 1)
    throw BadContent(what + " is not an integer");
  std::int64_t value = 0;
  check(H5Aread(attribute.get(), H5T_NATIVE_INT64, &value), "reading " + what);
  return value;
}

/// The names in a group, in HDF5's name order.
std::vector<std::string> member_names(hid_t group, const std::string& what) {
  std::vector<std::string> names;
  hsize_t index = 0;
  const herr_t status = H5Literate(
      group, H5_INDEX_NAME, H5_ITER_INC, &index,
      [](hid_t, const char* name, const H5L_info_t*, void* data) -> herr_t {
        try {
          static_cast<std::vector<std::string>*>(data)->emplace_back(name);
        } catch (...) {
          return -1;
        }
        return 0;
      },
      &names);
  check(status, "listing " + what);
  return names;
}

/// A dataset with its type and dataspace, opened by name in a group.
struct Dataset {
  Handle set, type, space;
  std::string path;
  H5S_class_t space_class = H5S_NO_CLASS;
  int rank = 0;
  hssize_t size = 0;

  Dataset(hid_t group, const std::string& group_name, const std::string& name)
      : path("/" + group_name + "/" + name) {
    set = Handle(H5Oopen(group, name.c_str(), H5P_DEFAULT), H5Oclose, "opening " + path);
    if (H5Iget_type(set.get()) != H5I_DATASET) throw BadContent(path + " is not a dataset");
    type = Handle(H5Dget_type(set.get()), H5Tclose, "H5Dget_type");
    space = Handle(H5Dget_space(set.get()), H5Sclose, "H5Dget_space");
    space_class = H5Sget_simple_extent_type(space.get());
    rank = H5Sget_simple_extent_ndims(space.get());
    size = H5Sget_simple_extent_npoints(space.get());
    if (space_class == H5S_NO_CLASS || rank < 0 || size < 0) fail("reading " + path);
  }

  void expect_class(H5T_class_t expected, const char* description) const {
    if (H5Tget_class(type.get()) != expected) throw BadContent(path + " is not " + description);
  }
};

template <typename T> std::vector<T> read_vector(const Dataset& d, hid_t memory_type) {
  if (!(d.space_class == H5S_NULL || (d.space_class == H5S_SIMPLE && d.rank == 1)))
    throw BadContent(d.path + " is not a 1-D array");
  std::vector<T> values(d.space_class == H5S_NULL ? 0 : static_cast<std::size_t>(d.size));
  if (!values.empty())
    check(H5Dread(d.set.get(), memory_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()),
          "reading " + d.path);
  return values;
}

Checkpoint read_hdf5(const std::string& path) {
  Handle access = property_list(H5P_FILE_ACCESS);
  check(H5Pset_fclose_degree(access.get(), H5F_CLOSE_STRONG), "H5Pset_fclose_degree");
#if H5_VERSION_GE(1, 10, 7)
  check(H5Pset_file_locking(access.get(), true, true), "H5Pset_file_locking");
#endif
  Handle file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, access.get()), H5Fclose, "opening the file");
  const htri_t has_format = H5Aexists(file.get(), "format");
  if (has_format < 0) fail("reading the root attributes");
  if (has_format == 0)
    throw BadContent("not an entangle checkpoint (no 'format' attribute; expected '" +
                     std::string(kFormat) + "')");
  const std::string format = read_string_attribute(file.get(), "format");
  if (format != kFormat)
    throw BadContent("not an entangle checkpoint (format '" + format + "', expected '" + kFormat +
                     "')");
  const htri_t has_version = H5Aexists(file.get(), "format_version");
  if (has_version < 0) fail("reading the root attributes");
  if (has_version == 0) throw BadContent("no 'format_version' attribute");
  const std::int64_t version = read_integer_attribute(file.get(), "format_version");
  if (version < 1 || version > kFormatVersion)
    throw BadContent("format_version " + std::to_string(version) +
                     " is not one this entangle reads (1 to " + std::to_string(kFormatVersion) +
                     ")");

  Checkpoint c;
  c.source = path;
  for (int g = 0; g < 4; ++g) {
    const std::string group_name = kGroups[g];
    const htri_t exists = H5Lexists(file.get(), group_name.c_str(), H5P_DEFAULT);
    if (exists < 0) fail("looking for /" + group_name);
    if (exists == 0) throw BadContent("no group /" + group_name);
    Handle group(H5Gopen2(file.get(), group_name.c_str(), H5P_DEFAULT), H5Gclose,
                 "opening /" + group_name + " (is it a group?)");
    for (const std::string& name : member_names(group.get(), "/" + group_name)) {
      const Dataset d(group.get(), group_name, name);
      switch (g) {
      case 0:
        d.expect_class(H5T_FLOAT, "an array of reals");
        c.reals[name] = read_vector<double>(d, H5T_NATIVE_DOUBLE);
        break;
      case 1:
        d.expect_class(H5T_INTEGER, "an array of integers");
        c.integers[name] = read_vector<std::int64_t>(d, H5T_NATIVE_INT64);
        break;
      case 2: {
        d.expect_class(H5T_FLOAT, "a real scalar");
        if (d.size != 1) throw BadContent(d.path + " is not one real");
        double value = 0.0;
        check(H5Dread(d.set.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, &value),
              "reading " + d.path);
        c.scalars[name] = value;
        break;
      }
      default:
        c.texts[name] = read_string(d.set.get(), d.type.get(), d.space.get(), false, d.path);
      }
    }
  }
  file.close("closing the file");
  return c;
}

template <typename Map>
const typename Map::mapped_type& entry(const Checkpoint& c, const Map& map, const std::string& name,
                                       const char* kind) {
  const auto it = map.find(name);
  if (it == map.end())
    throw InputError((c.source.empty() ? std::string("checkpoint") : c.source) + ": no " + kind +
                     " '" + name + "'");
  return it->second;
}

/// The increment of `checkpoint_NNNNNN.h5` (six digits or more), or -1 for another name.
long long increment_of(const std::string& name) {
  const std::string prefix = "checkpoint_", suffix = ".h5";
  if (name.size() < prefix.size() + 6 + suffix.size() || name.rfind(prefix, 0) != 0 ||
      name.compare(name.size() - suffix.size(), suffix.size(), suffix) != 0)
    return -1;
  const std::string digits =
      name.substr(prefix.size(), name.size() - prefix.size() - suffix.size());
  if (digits.size() > 12 ||
      !std::all_of(digits.begin(), digits.end(), [](char ch) { return ch >= '0' && ch <= '9'; }))
    return -1;
  return std::stoll(digits);
}

} // namespace

const std::vector<double>& Checkpoint::real_array(const std::string& name) const {
  return entry(*this, reals, name, "real array");
}

const std::vector<std::int64_t>& Checkpoint::integer_array(const std::string& name) const {
  return entry(*this, integers, name, "integer array");
}

double Checkpoint::scalar(const std::string& name) const {
  return entry(*this, scalars, name, "scalar");
}

const std::string& Checkpoint::text(const std::string& name) const {
  return entry(*this, texts, name, "text");
}

void write_checkpoint(const std::string& path, const Checkpoint& checkpoint) {
  const std::string temporary = path + ".tmp";
  try {
    for (const auto& [name, values] : checkpoint.reals) check_name("reals", name);
    for (const auto& [name, values] : checkpoint.integers) check_name("integers", name);
    for (const auto& [name, value] : checkpoint.scalars) check_name("scalars", name);
    for (const auto& [name, value] : checkpoint.texts) check_name("texts", name);
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error("cannot write checkpoint " + path + ": " + e.what());
  }
  try {
    silence_hdf5();
    write_hdf5(temporary, checkpoint);
    sync_path(temporary, false, true);
    std::error_code ec;
    fs::rename(temporary, path, ec);
    if (ec) throw std::runtime_error("cannot rename " + temporary + ": " + ec.message());
  } catch (const std::exception& e) {
    // Whatever file is at `temporary` now is ours (H5Fcreate truncates a leftover).
    std::error_code ec;
    if (fs::is_regular_file(temporary, ec)) fs::remove(temporary, ec);
    throw std::runtime_error("cannot write checkpoint " + path + ": " + e.what());
  }
  const fs::path folder = fs::path(path).parent_path();
  sync_path(folder.empty() ? "." : folder.string(), true, false);
}

Checkpoint read_checkpoint(const std::string& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw InputError(path + ": cannot open file (no such file)");
  if (!fs::is_regular_file(path, ec)) throw InputError(path + ": not a regular file");
  silence_hdf5();
  const htri_t is_hdf5 = H5Fis_hdf5(path.c_str());
  if (is_hdf5 < 0) throw InputError(path + ": cannot open file: " + hdf5_reason());
  if (is_hdf5 == 0) throw InputError(path + ": not an HDF5 file (an entangle checkpoint is HDF5)");
  try {
    return read_hdf5(path);
  } catch (const BadContent& e) {
    throw InputError(path + ": " + e.what());
  } catch (const Hdf5Failure& e) {
    throw InputError(path + ": damaged or unreadable checkpoint: " + e.what());
  } catch (const std::bad_alloc&) {
    throw InputError(path + ": damaged checkpoint (an array too large for memory)");
  } catch (const std::length_error&) {
    throw InputError(path + ": damaged checkpoint (an array too large for memory)");
  }
}

CheckpointSeries::CheckpointSeries(std::string directory, int keep)
    : directory_(std::move(directory)), keep_(keep) {
  if (keep_ < 1)
    throw std::invalid_argument("CheckpointSeries: keep must be >= 1, not " +
                                std::to_string(keep_));
}

std::string CheckpointSeries::file_name(int increment) {
  if (increment < 0)
    throw std::invalid_argument("checkpoint increment must be >= 0, not " +
                                std::to_string(increment));
  std::string digits = std::to_string(increment);
  if (digits.size() < 6) digits.insert(0, 6 - digits.size(), '0');
  return "checkpoint_" + digits + ".h5";
}

std::string CheckpointSeries::save(int increment, const Checkpoint& checkpoint) const {
  const std::string path = (fs::path(directory_) / file_name(increment)).string();
  std::error_code ec;
  fs::create_directories(directory_, ec);
  if (ec)
    throw std::runtime_error("cannot write checkpoint " + path + ": cannot create " + directory_ +
                             ": " + ec.message());
  write_checkpoint(path, checkpoint);
  const std::vector<std::string> files = list();
  const std::size_t keep = static_cast<std::size_t>(keep_);
  for (std::size_t i = 0; i + keep < files.size(); ++i) fs::remove(files[i], ec);
  return path;
}

std::vector<std::string> CheckpointSeries::list() const {
  std::vector<std::pair<long long, std::string>> found;
  std::error_code ec;
  for (fs::directory_iterator it(directory_, ec), end; !ec && it != end; it.increment(ec)) {
    const long long number = increment_of(it->path().filename().string());
    std::error_code type_ec;
    if (number >= 0 && it->is_regular_file(type_ec))
      found.emplace_back(number, it->path().string());
  }
  std::sort(found.begin(), found.end());
  std::vector<std::string> paths;
  paths.reserve(found.size());
  for (auto& [number, path] : found) paths.push_back(std::move(path));
  return paths;
}

std::string CheckpointSeries::latest() const {
  const std::vector<std::string> files = list();
  return files.empty() ? std::string() : files.back();
}

} // namespace entangle::io
