#pragma once

// STL
#include <cstddef>
#include <string>
#include <vector>

// v2x_perception
#include "v2x_perception/core/dynamic_occupancy_grid.hpp"

namespace v2x_perception
{
/*! A planar pose: position [m] and heading [rad] in the grid frame. */
struct Pose2D
{
  double x = 0.0;
  double y = 0.0;
  double yaw = 0.0;
};

/*! A 2D laser scan, as sensor_msgs/LaserScan carries it, without ROS types. */
struct LaserScanView
{
  double angle_min = 0.0;        //!< [rad]
  double angle_increment = 0.0;  //!< [rad]
  double angle_max = 0.0;        //!< [rad], only used to validate the number of ranges
  double range_min = 0.0;        //!< [m]
  double range_max = 0.0;        //!< [m]
  const float* ranges = nullptr;  //!< [m]; REP 117: NaN = invalid, +inf = no return, -inf = too close
  size_t count = 0;
  double stamp_s = 0.0;  //!< [s]
};

/*! What one integration did with the beams. */
struct ScanStats
{
  size_t hits = 0;        //!< beams with an echo in [range_min, range_max)
  size_t no_return = 0;   //!< +inf or >= range_max (or 0 with zero_range_is_no_return): cleared up to the clearing range
  size_t too_close = 0;   //!< -inf (REP 117: an object within range_min): nothing cleared, nothing marked
  size_t ignored = 0;     //!< NaN or below range_min, or an end point absurdly far from the grid
  size_t hits_outside_grid = 0;
};

struct ScanIntegratorParams
{
  //! No-return beams (inf, >= range_max) clear free space up to this range [m], capped at the
  //! scan's range_max. 0 disables clearing (the paper's behaviour, which leaves stale cells).
  double no_return_clear_range_m = 20.0;
  //! Echoes farther than this are integrated as no-return beams [m] (0 = use range_max).
  double max_hit_range_m = 0.0;
  //! Drivers that send 0 for "no echo" instead of REP 117's +inf (several SICK and Hokuyo
  //! drivers): 0 is then a no-return beam and clears; otherwise it is below range_min and ignored.
  //! (Drivers that send range_max + 1 need nothing: >= range_max is no return already.)
  bool zero_range_is_no_return = false;
  //! Echoes are grouped into segments (consecutive beams whose ranges differ by less than the
  //! adaptive breakpoint distance of Borges and Aldon, a surface seen at down to 10 deg plus 3
  //! sigma of range noise, or three consecutive echoes on a line within 3 cm and 1.5 m apart at
  //! most: a surface seen at grazing incidence). On a segment of at least 3 echoes and 1 m of
  //! which most are not motion, every echo is a static hit, even in a cell seen free or dynamic
  //! before: a wall or kerb whose echoes fall on a cell boundary, or whose end was seen free
  //! through a gap, stays out of the dynamic layer while driving. On a shorter one (an object: a
  //! pedestrian is a segment of its own) of which most are motion, every echo is a dynamic hit,
  //! also where it stood (an object walking out of the static layer moves as a whole). false:
  //! every echo is judged by its cell alone.
  bool structure_by_segment = true;
  //! An isolated echo is a static hit unless its cell is dynamic already: one alone in its
  //! segment (a thin pole, an object beyond the range at which it gives two echoes, the end of a
  //! kerb seen from afar), except next to a beam whose echo lies in front of it on an object (the
  //! visible sliver of something that object hides), and the echoes of a line of three or more
  //! each farther from the next than the breakpoint distance (a kerb or wall seen at grazing
  //! incidence from afar, whose echoes lie a metre and more apart). An object's outline gives
  //! close echoes; on its own an isolated echo cannot tell an object from the end of a surface
  //! whose cells were seen free from elsewhere (through a crossing, past its end).
  bool isolated_echoes_static = true;
  //! A dynamic cell that no beam crossed, lying between two neighbouring beams whose echoes both
  //! lie beyond it, is seen free: at range the beams pass more than a cell apart and would leave the
  //! cells a walker left in stripes between them.
  bool clear_between_beams = true;

  std::string validate() const;
};

/*!
 * Inverse sensor model of a 2D lidar: for every beam, exact traversal of the cells it passes
 * through (free evidence) and the cell of its echo (hit evidence), fed into a
 * DynamicOccupancyGrid. All hits of a scan are applied before the free cells, so a cell that holds
 * an echo is never cleared in the same scan by a neighbouring beam.
 *
 * A no-return beam carries no range: it clears until it reaches a cell the static layer holds as
 * occupied structure, where the missing echo is best explained by a dropout (dark or glass
 * surface) and whatever lies behind stays as it was. Dynamic cells are cleared as usual, so the
 * cells a pedestrian left in front of an open door are freed.
 */
class ScanIntegrator
{
public:
  explicit ScanIntegrator(const ScanIntegratorParams& params);

  /*!
   * Checks a scan's shape: finite angles, positive increment, range_max > range_min, and
   * a number of ranges matching (angle_max - angle_min) / angle_increment + 1 (one beam of
   * tolerance for the rounding conventions of different drivers).
   * @return an empty string, or what is wrong.
   */
  static std::string validate(const LaserScanView& scan);

  /*! Integrates one scan taken from sensor_pose (laser frame in the grid frame). */
  ScanStats integrate(const LaserScanView& scan, const Pose2D& sensor_pose, DynamicOccupancyGrid& grid);

private:
  struct Beam
  {
    double end_x, end_y;  // continuous grid coordinates of the beam's end
    bool no_return;
  };
  struct Hit
  {
    size_t cell;       // linear cell index, or kOutside
    uint32_t segment;  // index of its segment's first hit in hits_
    uint32_t beam;     // index of its beam in the scan
    float x, y;        // echo point, continuous grid coordinates [cells]
    bool close_join;   // on a segment's first hit: some echo of it joined within the breakpoint distance
  };
  static bool collinear(const Hit& a, const Hit& b, double px, double py, double inv_res);
  static constexpr size_t kOutside = static_cast<size_t>(-1);
  void applyHits(DynamicOccupancyGrid& grid);
  //! The segment hits_[first, end) is of isolated echoes (isolated_echoes_static).
  bool isolated(size_t first, size_t end) const;
  void clearBetweenBeams(const LaserScanView& scan, double sx, double sy, double yaw, DynamicOccupancyGrid& grid);
  ScanIntegratorParams params_;
  std::vector<Beam> beams_;
  std::vector<Hit> hits_;
  std::vector<uint32_t> between_;
  double min_length2_cells_ = 0.0;  // squared minimum structure segment length [cells^2]
  std::vector<float> reach_;  // per beam: range of its echo [cells] (0: no echo)
};

}  // namespace v2x_perception
