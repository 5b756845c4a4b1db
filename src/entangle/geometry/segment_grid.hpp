#pragma once
/// @file
/// A uniform grid over a periodic box for finding pairs of close segments in about linear
/// time (the broad phase of distance checks and, later, of contact detection).

#include <array>
#include <cstdint>
#include <functional>
#include <vector>

#include "entangle/core/types.hpp"
#include "entangle/geometry/periodic_box.hpp"

namespace entangle::geometry {

/// Segments are added with an integer id; `for_each_candidate` visits every stored segment
/// that may be closer than `cutoff` to a query segment, in a deterministic order (cell by
/// cell, then insertion order). Along an axis where the box is narrower than
/// 2 (cutoff + max_segment_length), several periodic images of a segment can be close: all
/// those that may be are visited (a segment's own images are not: it is not stored when it
/// is queried).
class SegmentGrid {
public:
  /// `cutoff`: the distance of interest; `max_segment_length`: an upper bound on the length of
  /// the segments that will be added (cells are at least cutoff + max_segment_length wide).
  SegmentGrid(const PeriodicBox& box, double cutoff, double max_segment_length);

  /// Adds the segment [a, b] (any periodic image; it is stored by its wrapped midpoint).
  void add(int id, const Vec3& a, const Vec3& b);
  /// Candidates for segment [a, b] (not stored): calls `visit(id, a2, b2)` for every stored
  /// segment in the neighbouring cells, with [a2, b2] its periodic image nearest to [a, b]
  /// (minimum image of the midpoints).
  void for_each_candidate(
      const Vec3& a, const Vec3& b,
      const std::function<void(int id, const Vec3& a2, const Vec3& b2)>& visit) const;
  std::size_t size() const { return segments_.size(); }
  /// Removes the segment added last.
  void pop_back();

private:
  struct Stored {
    int id;
    int bucket;
    Vec3 a;
    Vec3 b;
  };
  int cell_index(const Vec3& wrapped_point) const;
  PeriodicBox box_;
  std::array<int, 3> cells_{};
  std::array<int, 3> images_{}; ///< images visited each way beyond the nearest, per axis
  Vec3 cell_size_;
  std::vector<std::vector<int>> buckets_; ///< indices into segments_
  std::vector<Stored> segments_;
};

} // namespace entangle::geometry
