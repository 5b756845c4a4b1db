#include "entangle/geometry/segment_grid.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace entangle::geometry {

SegmentGrid::SegmentGrid(const PeriodicBox& box, double cutoff, double max_segment_length)
    : box_(box) {
  const double min_cell = cutoff + max_segment_length;
  if (!(min_cell > 0.0)) throw std::invalid_argument("SegmentGrid: cutoff must be > 0");
  for (int k = 0; k < 3; ++k) {
    if (!(box.lengths(k) > 0.0)) throw std::invalid_argument("SegmentGrid: empty box");
    // Along an axis narrower than 2 (cutoff + segment length), more than the nearest image
    // can be close: all those within reach are visited.
    images_[static_cast<std::size_t>(k)] =
        box.lengths(k) > 2.0 * min_cell
            ? 0
            : static_cast<int>(std::ceil(min_cell / box.lengths(k) + 0.5));
    // At least 3 cells per axis so that the 27 neighbours are distinct; fewer cells than that
    // (a box under three cutoffs wide) fall back to one cell scanned with every image.
    cells_[static_cast<std::size_t>(k)] =
        std::max(1, static_cast<int>(std::floor(box.lengths(k) / min_cell)));
    if (cells_[static_cast<std::size_t>(k)] < 3) cells_[static_cast<std::size_t>(k)] = 1;
    cell_size_(k) = box.lengths(k) / cells_[static_cast<std::size_t>(k)];
  }
  buckets_.resize(static_cast<std::size_t>(cells_[0]) * static_cast<std::size_t>(cells_[1]) *
                  static_cast<std::size_t>(cells_[2]));
}

int SegmentGrid::cell_index(const Vec3& w) const {
  std::array<int, 3> c{};
  for (int k = 0; k < 3; ++k)
    c[static_cast<std::size_t>(k)] =
        std::min(cells_[static_cast<std::size_t>(k)] - 1, static_cast<int>(w(k) / cell_size_(k)));
  return (c[2] * cells_[1] + c[1]) * cells_[0] + c[0];
}

void SegmentGrid::add(int id, const Vec3& a, const Vec3& b) {
  const Vec3 mid = 0.5 * (a + b);
  const Vec3 wrapped = box_.wrap(mid);
  const Vec3 offset = wrapped - mid;
  const int bucket = cell_index(wrapped);
  segments_.push_back({id, bucket, a + offset, b + offset});
  buckets_[static_cast<std::size_t>(bucket)].push_back(static_cast<int>(segments_.size()) - 1);
}

void SegmentGrid::pop_back() {
  if (segments_.empty()) return;
  buckets_[static_cast<std::size_t>(segments_.back().bucket)].pop_back(); // last added there too
  segments_.pop_back();
}

void SegmentGrid::for_each_candidate(
    const Vec3& a, const Vec3& b,
    const std::function<void(int, const Vec3&, const Vec3&)>& visit) const {
  const Vec3 mid = 0.5 * (a + b);
  const Vec3 wrapped = box_.wrap(mid);
  std::array<int, 3> c{};
  for (int k = 0; k < 3; ++k)
    c[static_cast<std::size_t>(k)] = std::min(cells_[static_cast<std::size_t>(k)] - 1,
                                              static_cast<int>(wrapped(k) / cell_size_(k)));
  const int span_x = cells_[0] >= 3 ? 1 : 0;
  const int span_y = cells_[1] >= 3 ? 1 : 0;
  const int span_z = cells_[2] >= 3 ? 1 : 0;
  for (int dz = -span_z; dz <= span_z; ++dz)
    for (int dy = -span_y; dy <= span_y; ++dy)
      for (int dx = -span_x; dx <= span_x; ++dx) {
        const int cx = (c[0] + dx + cells_[0]) % cells_[0];
        const int cy = (c[1] + dy + cells_[1]) % cells_[1];
        const int cz = (c[2] + dz + cells_[2]) % cells_[2];
        for (int index :
             buckets_[static_cast<std::size_t>((cz * cells_[1] + cy) * cells_[0] + cx)]) {
          const Stored& s = segments_[static_cast<std::size_t>(index)];
          // The periodic translation that brings the stored segment nearest to [a, b].
          const Vec3 stored_mid = 0.5 * (s.a + s.b);
          const Vec3 shift = mid + box_.minimum_image(stored_mid - mid) - stored_mid;
          for (int mz = -images_[2]; mz <= images_[2]; ++mz)
            for (int my = -images_[1]; my <= images_[1]; ++my)
              for (int mx = -images_[0]; mx <= images_[0]; ++mx) {
                const Vec3 more = Vec3(mx, my, mz).cwiseProduct(box_.lengths);
                visit(s.id, s.a + shift + more, s.b + shift + more);
              }
        }
      }
}

} // namespace entangle::geometry
