#pragma once
/// @file
/// Contact detection (seed section 3): proximity zones between close parts of fibre
/// centrelines (3.2), the intermediate geometry of each zone (eq. 9), contact checking points
/// spread on it (3.3), and at each point a contact element: the two centroids in the normal
/// plane of the intermediate geometry, the two material particles on the section borders and
/// the contact normal (3.4). A uniform grid over the (periodic) box finds the close pairs of
/// elements in about linear time; the seed's construction runs on those.

#include <Eigen/Core>

#include <array>
#include <map>
#include <optional>
#include <vector>

#include "entangle/contact/contact_element.hpp"
#include "entangle/core/types.hpp"
#include "entangle/geometry/periodic_box.hpp"
#include "entangle/model/fibre_model.hpp"

namespace entangle::contact {

/// Detection parameters (case keys `contact.*`; lengths in radii of the thinner fibre).
struct DetectionSettings {
  double proximity = 1.0;           ///< a zone where the surfaces are closer than this
  double point_spacing = 1.0;       ///< spacing of the contact checking points on a zone
  int min_points = 3;               ///< at least this many points per zone
  double self_exclusion = 8.0;      ///< a fibre's parts closer than this along it never touch
  double parallel_angle_deg = 15.0; ///< below: the normal is the centroid direction
  double crossing_angle_deg = 30.0; ///< above: the normal is the tangents' cross product
  /// A zone's point nearest to a local minimum of the element chords' distance moves onto it
  /// when it sees the fibres further apart than the chords there by more than this (radii).
  double closest_tolerance = 0.05;
  /// In a patched zone (Zone::patched), around each local minimum of the chords' distance
  /// where the fibres cross at more than the parallel angle, a patch of (2k + 1)^2 points on
  /// a lattice of material points of both fibres instead of the line's (0: none).
  int crossing_patch = 0;
  /// A point's load falls off with the offset of its two centroids across its normal (radii
  /// of the thinner fibre): full up to a quarter of this, none beyond it (a smoothstep
  /// between), the point then dropped; a patch's points keep theirs. At a crossing the points
  /// of a zone off its closest approach pair centroids that do not face each other along the
  /// crossing normal: each carries the crossing's penetration as its own, and its gap moves
  /// with the normal's smallest turn times that offset (ContactElementGeometry::weight;
  /// docs/theory.md §5, "What a rebuild changes"). 0 (the default): every point its full load.
  double lateral_reach = 0.0;
  /// Where a point's normal is the common perpendicular of its two elements' chords (the
  /// crossing regime, or a closest approach inside both chords), its element follows the
  /// chords within the increment (ContactInput::follow_normal): the gap is then the same at
  /// every point of the crossing, wherever along the chords a rebuild puts them.
  bool follow_normal = false;
};

/// A zone (seed eq. 8): [a_i, b_i] x [a_j, b_j] in reference arc length, with the periodic
/// image of line j (`image`, in box lengths) that is close to line i. b_j < a_j when the
/// fibres run in opposite directions (so that both intervals are walked the same way).
/// A line is a chain of fibres tied across the box faces (model::Fibre::chain), one line of
/// the sample cut at the faces: a zone goes on across a tie as the line does. `fibre_i` and
/// `fibre_j` are the lines' first fibres, the arc lengths along the lines from their starts
/// (model::Fibre::chain_offset), the image that of line j's pieces placed as they continue
/// its first fibre (model::Fibre::chain_image). A fibre alone is its own line.
struct Zone {
  int fibre_i = 0;
  int fibre_j = 0;
  Eigen::Vector3i image = Eigen::Vector3i::Zero();
  double a_i = 0, b_i = 0, a_j = 0, b_j = 0;
  double min_distance = 0; ///< smallest axis distance found in it
  /// Its crossings sampled by patches of points (DetectionSettings::crossing_patch): set on a
  /// zone whose elements the fibres kept sliding past (ContactSet::patch_slid_zones), kept by
  /// the zones that overlap it at later detections.
  bool patched = false;
};

/// One turn round each of a zone's lines where it closes on itself (a ring through the
/// periodic box: model::Fibre::loop_length, loop_image of the line's first fibre); zero for
/// an open line. A zone of a ring may reach across the ring's head: its arc lengths then run
/// below 0 or beyond the period, the points there being those of the next or last turn.
struct ZoneLoops {
  double period_i = 0.0;
  double period_j = 0.0;
  Eigen::Vector3i loop_i = Eigen::Vector3i::Zero();
  Eigen::Vector3i loop_j = Eigen::Vector3i::Zero();
  bool any() const { return period_i > 0.0 || period_j > 0.0; }
};
ZoneLoops zone_loops(const model::FibreModel& model, const Zone& z);

/// The same zone described `turns_i` turns further round ring i and `turns_j` round ring j:
/// its intervals shifted by the periods, its image by what the turns shift the lines.
Zone turned(const Zone& z, const ZoneLoops& loops, int turns_i, int turns_j);

/// How much two zones share: the lengths their intervals overlap along fibre i plus along
/// fibre j; negative when they are of other fibres or images, or apart along either fibre
/// (the same zone one increment later shares the most with its former self: two zones of
/// one pair of fibres can abut along one of them). On rings (`loops`), `b` is compared as it
/// is and a turn either way round each ring, and `turns` (if given) receives the turns of the
/// description of `b` that shares the most with `a` (turned(b, loops, turns)).
double zone_overlap(const Zone& a, const Zone& b, const ZoneLoops& loops = {},
                    std::array<int, 2>* turns = nullptr);

/// Zones by their lines and image: zone_overlap is negative between zones of two keys, so
/// that matching a zone looks only at the zones of its key (a random sample is one line, and
/// its zones are told apart by their images). A zone on a ring is keyed by its lines alone:
/// its image depends on the turn it is described on.
using ZoneKey = std::array<int, 5>;
inline ZoneKey zone_key(const Zone& z, bool on_a_ring = false) {
  if (on_a_ring) return {z.fibre_i, z.fibre_j, 0, 0, -1};
  return {z.fibre_i, z.fibre_j, z.image(0), z.image(1), z.image(2)};
}
/// Whether either line of `z` is a ring (model::Fibre::loop_image).
bool on_a_ring(const model::FibreModel& model, const Zone& z);
/// The indices of `zones` grouped by the key of the Zone that `get` gives of each, each group
/// in the order of the zones.
template <class Range, class Get>
std::map<ZoneKey, std::vector<int>> zones_by_key(const model::FibreModel& model, const Range& zones,
                                                 Get get) {
  std::map<ZoneKey, std::vector<int>> out;
  int k = 0;
  for (const auto& z : zones) {
    const Zone& zone = get(z);
    out[zone_key(zone, on_a_ring(model, zone))].push_back(k++);
  }
  return out;
}

/// A contact element as built: which beam elements, which particles, which normal.
struct ContactElementGeometry {
  int zone = 0;
  int element_i = 0; ///< global beam element index
  int element_j = 0;
  Particle particle_i;
  Particle particle_j;
  Vec3 normal = Vec3::UnitZ();  ///< from j to i
  Vec3 offset_j = Vec3::Zero(); ///< translation of fibre j's image (image times the lengths)
  /// The periodic image of element j's fibre met by element i's (box lengths): the zone's
  /// image of the lines, plus the pieces' own along their lines.
  Eigen::Vector3i image = Eigen::Vector3i::Zero();
  /// Reference arc lengths of the particles along the zone's lines (history matching).
  double abscissa_i = 0;
  double abscissa_j = 0;
  /// The share of the zone's penalty this point carries, in (0, 1]
  /// (DetectionSettings::lateral_reach).
  double weight = 1.0;
  /// The normal follows the chords of the two elements (DetectionSettings::follow_normal).
  bool follow_normal = false;
};

/// The geometric search: close element pairs, zones, contact elements. `previous_normals`,
/// when given, orient the normals of zones that persist from the previous increment
/// (matched by lines, image and overlap along line i), so that fibres that have come to
/// interpenetrate are pushed back, not through.
struct Detection {
  std::vector<Zone> zones;
  std::vector<ContactElementGeometry> elements;
  /// The deepest overlap of two fibres' sections anywhere: the sections' extents along the
  /// line between the centroid lines (element chords, the beams' own geometry; a section
  /// spans r |G^T u| along u with G its two directors) less the distance of the lines, in
  /// radii of the thinner, with its fibres (0 and -1, -1 where no two fibres overlap).
  double deepest_overlap = 0.0;
  int overlap_fibre_i = -1;
  int overlap_fibre_j = -1;
};

struct PreviousZone {
  Zone zone;
  /// Normals of the zone's contact points at the last increment, with their abscissas on both
  /// fibres (the normal turns along a zone where a fibre wraps around another: each point is
  /// oriented like the previous one nearest to it along both fibres; along one alone is not
  /// enough, since all the points of a wrap sit at one abscissa of the fibre wrapped around).
  struct PointNormal {
    double abscissa_i;
    double abscissa_j;
    Vec3 normal;
  };
  std::vector<PointNormal> normals;
};

Detection detect_contacts(const model::FibreModel& model, const VecX& state,
                          const std::optional<geometry::PeriodicBox>& box,
                          const DetectionSettings& settings,
                          const std::vector<PreviousZone>& previous = {});

} // namespace entangle::contact
