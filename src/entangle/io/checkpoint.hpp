#pragma once
/// @file
/// Checkpoint files (HDF5, docs/outputs.md): a generic record of named arrays, scalars and
/// texts, all that a restart needs, and the series of them that a run keeps in a folder.
/// This module knows nothing about physics; the caller decides what the names mean.

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace entangle::io {

/// A snapshot of a run: named arrays, scalars and texts. Names are non-empty, contain no '/'
/// and are not "." (they become HDF5 dataset names; any other UTF-8 is fine). Arrays may be
/// empty. Doubles round-trip bitwise (+-0, denormals, infinities and NaN payloads included);
/// texts round-trip byte for byte (any length, newlines, UTF-8, even NUL characters).
struct Checkpoint {
  std::map<std::string, std::vector<double>> reals;          ///< e.g. "state"
  std::map<std::string, std::vector<std::int64_t>> integers; ///< e.g. "contact_states"
  std::map<std::string, double> scalars;                     ///< e.g. "load_factor"
  std::map<std::string, std::string> texts;                  ///< e.g. "case_yaml", "history_csv"
  /// The file it was read from (empty for one built in memory): named in the errors of the
  /// accessors below. Not written.
  std::string source;

  /// The entry `name`; throws InputError naming `source` and the entry when it is missing.
  const std::vector<double>& real_array(const std::string& name) const;
  const std::vector<std::int64_t>& integer_array(const std::string& name) const;
  double scalar(const std::string& name) const;
  const std::string& text(const std::string& name) const;
};

/// Writes `checkpoint` to `path` atomically: to `path + ".tmp"` in the same folder, flushed,
/// closed and synced to disk, then renamed over `path`. Throws std::runtime_error naming the
/// path and the reason (HDF5's or the system's) on failure, or on a bad name; a failed write
/// leaves no temporary file and does not touch an existing `path`.
void write_checkpoint(const std::string& path, const Checkpoint& checkpoint);

/// Reads a checkpoint written by write_checkpoint. Throws InputError naming the file and what
/// is wrong: missing, not HDF5, not an entangle checkpoint (the `format` attribute), a newer
/// `format_version`, a missing group, an entry of the wrong type or shape, a damaged file.
/// Never prints HDF5's error stack: both functions turn HDF5's automatic error printing off for
/// the calling thread, for good (entangle reports every HDF5 error itself).
Checkpoint read_checkpoint(const std::string& path);

/// The checkpoints of a run in one folder: files `checkpoint_NNNNNN.h5`, NNNNNN the increment
/// number (6 digits, more for numbers beyond 999999).
class CheckpointSeries {
public:
  /// The series in `directory` (created by the first save if missing), keeping the `keep`
  /// highest-numbered files (`keep` >= 1, else std::invalid_argument).
  explicit CheckpointSeries(std::string directory, int keep = 2);

  /// Writes the checkpoint of `increment` (>= 0, else std::invalid_argument) atomically
  /// (write_checkpoint; a file of the same number is replaced), then deletes the lowest-numbered
  /// files beyond `keep` (a file that cannot be deleted is left). Returns its path. Files
  /// numbered above `increment` (from a run that went further before a restart) count as
  /// newer and are kept.
  std::string save(int increment, const Checkpoint& checkpoint) const;

  /// The path of the highest-numbered checkpoint, or empty when there is none. Only whole
  /// files count: a `*.tmp` left by a run killed while writing is ignored.
  std::string latest() const;

  /// The paths of all checkpoints, by increasing number.
  std::vector<std::string> list() const;

  /// `checkpoint_NNNNNN.h5` for `increment`.
  static std::string file_name(int increment);

  const std::string& directory() const { return directory_; }
  int keep() const { return keep_; }

private:
  std::string directory_;
  int keep_;
};

} // namespace entangle::io
