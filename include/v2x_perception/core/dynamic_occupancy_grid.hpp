#pragma once

// STL
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

// v2x_perception
#include "v2x_perception/core/grid_geometry.hpp"
#include "v2x_perception/core/probability_bands.hpp"

namespace v2x_perception
{
/*!
 * Parameters of the static/dynamic sensor model. Probabilities are converted to log-odds once.
 * validate() returns an empty string or a message naming the offending field.
 */
struct DynamicGridParams
{
  //! Static layer, hit on a cell not known to be free (mapping of unknown structure) [p].
  double static_hit_probability = 0.7;
  //! Static layer, beam passes through the cell [p].
  double static_miss_probability = 0.4;
  //! Static layer, hit on a cell known to be free: slow, long-term learning [p].
  double static_slow_hit_probability = 0.505;
  //! Clamping of the static layer [p]; the minimum must lie below the 0.1 free band edge.
  double static_min_probability = 0.03;
  double static_max_probability = 0.97;
  //! A hit is evidence of motion only where the static layer is below this [p]: the cell was
  //! seen free before. Unknown cells (0.5) therefore never become dynamic.
  double static_free_threshold = 0.12;
  //! Dynamic layer, hit on a free cell: p_d <- 1 - (1 - p_d)(1 - this) [p].
  double dynamic_hit_probability = 0.8;
  //! Dynamic layer, cell seen free: p_d <- p_d * this.
  double dynamic_free_factor = 0.2;
  //! Dynamic layer, exponential decay time constant while the cell is not observed [s].
  double dynamic_decay_time_s = 2.0;
  //! A hit next to static structure (a cell within this many cells with P_s > 0.5) is not
  //! evidence of motion: range noise makes echoes of a wall flicker between neighbouring cells.
  //! 0 disables the check.
  int static_neighbourhood_cells = 1;
  //! A dynamic cell keeps accepting dynamic evidence while p_d is above this, even once the
  //! static layer has slowly risen past static_free_threshold (standing pedestrians) [p].
  double dynamic_keep_threshold = 0.1;
  //! Dynamic cells below this are dropped from the active set (p_d set to 0) [p].
  double dynamic_min_probability = 0.01;
  //! Gmapping-style binary export: occupied (100) above this total probability [p].
  double binary_occupied_threshold = 0.25;
  //! Export free cells (below 0.1) as -1, exactly as the paper's Table 1 does, instead of 0.
  bool free_as_unknown = false;
  //! A no-return beam stops at static structure (a dropout on a dark or glass surface) only if
  //! the structure had an echo within this time, in its cell or a neighbour [s]; older, the
  //! object that stood there has gone and the beam clears it (a pedestrian who stood next to the
  //! robot at start-up and walked into open space). Cells seeded from a map prior always stop it.
  //! 0 = always stop.
  double dropout_hold_s = 0.5;

  std::string validate() const;
};

/*!
 * The paper's dynamic probabilistic occupancy grid: P_O(k) = P_O,s + P_O,d(k).
 *
 * The static layer is a clamped log-odds occupancy map. The dynamic layer holds, per cell, the
 * probability that a moving object occupies it now. The total is the probabilistic sum
 * P = 1 - (1 - P_s)(1 - P_d): it equals P_s + P_d where the layers do not overlap (the paper's
 * sum), never exceeds 1, and is exactly P_s where P_d = 0.
 *
 * Cells that only ever had free evidence export as free (also in the binary grid, where
 * Gmapping's frequency model gives 0 for them): one beam through an unknown cell moves
 * it from 0.5 to 0.4 only, which Table 1 would paint as band 70 although nothing was ever seen
 * there (the fringe at the end of the clearing range, rays through unmapped gaps).
 *
 * Cost is proportional to the cells a scan touches plus the active dynamic cells: decay is applied
 * lazily from a per-cell time stamp, and the exported band grids are kept up to date cell by cell,
 * so no operation per scan walks the whole grid.
 */
class DynamicOccupancyGrid
{
public:
  DynamicOccupancyGrid(const GridGeometry& geometry, const DynamicGridParams& params);

  const GridGeometry& geometry() const { return geometry_; }
  const DynamicGridParams& params() const { return params_; }
  /*!
   * New model parameters from the next update on (run-time tuning); the evidence is kept.
   * @throws std::invalid_argument if they are invalid or change free_as_unknown or
   *         binary_occupied_threshold (what every exported cell already holds): nothing changes then.
   */
  void setParams(const DynamicGridParams& params);

  /*! Starts an update at time stamp_s [s]; observations until endUpdate() belong to it. */
  void beginUpdate(double stamp_s);
  /*!
   * Evidence that a beam ended in this cell (a hit). Within one update only the first
   * observation of a cell counts, so report all hits before the free cells: a hit is not undone
   * by a neighbouring beam that grazes the same cell. The context is what the scan says about the
   * echo (ScanIntegrator's segments), whatever the cell's history: kOnStructure, it belongs to
   * static structure (a static hit); kOnMover, to an object that moves (a dynamic hit, also in
   * observed cells the static layer holds: the part of a pedestrian still where it stood).
   */
  enum class EchoContext : uint8_t
  {
    kCellOnly,     //!< judged by the cell alone
    kOnStructure,  //!< on a segment of the scan that is mostly structure
    kOnMover,      //!< on a short segment (an object) with motion in it
    kLone,         //!< the only echo of its segment: motion only where the cell is dynamic already
  };
  inline void observeHit(size_t cell, EchoContext context = EchoContext::kCellOnly);
  /*!
   * Whether observeHit() would take an echo in this cell as motion: the cell is dynamic already
   * (p_d >= dynamic_keep_threshold: an object leaving the static layer stays dynamic next to its
   * old cells), or was seen free and no static structure lies within static_neighbourhood_cells.
   */
  inline bool hitIsMotion(size_t cell) const;
  /*! Evidence that a beam passed through this cell (free). */
  inline void observeFree(size_t cell);
  /*!
   * Free evidence along a beam: observeFree() on every cell of the exact traversal from (x0, y0)
   * to (x1, y1), in continuous grid coordinates (cells), in order; the same result as
   * traverseRay() with observeFree(), faster. With stop_at_static_structure the beam ends before
   * the first cell the static layer holds as occupied (staticOccupied(), as it stands at that
   * moment of the update), as a no-return beam does.
   */
  void observeFreeAlongRay(double x0, double y0, double x1, double y1, bool stop_at_static_structure);
  /*! The cells with dynamic evidence (p_d > 0), in no particular order. */
  const std::vector<uint32_t>& activeCells() const { return active_; }
  /*! The cell has been observed (hit or free) in the current update. */
  bool observedInThisUpdate(size_t cell) const { return cells_[cell].touched_in == update_id_; }
  /*! Applies decay to the dynamic cells not observed in this update and refreshes the exports. */
  void endUpdate();

  /*!
   * Moves the grid origin by whole cells (rolling window), keeping the overlapping evidence.
   * Newly exposed cells are unknown. O(cells).
   */
  void shiftOrigin(int dx_cells, int dy_cells);

  /*!
   * Seeds the static layer from a prior map (the StaticMappingNodelet's static_map, a Gmapping or
   * map_server map; nav_msgs/OccupancyGrid values in percent, -1 unknown), matched by world position
   * (the map cell under each grid cell's centre). Only cells no scan has observed are seeded (a
   * newer map re-seeds the cells an older one seeded), so live evidence always wins; after a
   * rolling-window shift the seeded cells count as observed. Values >= occupied_percent start as static structure
   * (static_max_probability), 0 <= value < free_percent as seen free (static_min_probability; motion
   * there is dynamic from the first scan), others stay unknown. Returns the cells seeded. O(cells).
   */
  size_t seedStatic(const GridGeometry& map, const int8_t* map_cells, int occupied_percent = 65,
                    int free_percent = 20);

  /*! The static layer holds the cell as occupied structure (band 100). */
  bool staticOccupied(size_t cell) const { return cells_[cell].static_logodds >= l_band_edges_[3]; }
  /*! A no-return beam ends here: static structure with an echo within dropout_hold_s near it. */
  bool stopsNoReturnBeam(size_t cell) const
  {
    return staticOccupied(cell) && (params_.dropout_hold_s <= 0.0 || hitRecentlyNear(cell));
  }

  // --- per-cell queries (probabilities at the time of the last update) ---
  bool observed(size_t cell) const { return cells_[cell].observed != 0; }
  float staticProbability(size_t cell) const;
  float dynamicProbability(size_t cell) const { return cells_[cell].dynamic_prob; }
  float totalProbability(size_t cell) const;

  // --- exports, kept up to date by endUpdate(), in nav_msgs/OccupancyGrid layout ---
  const std::vector<int8_t>& totalBands() const { return total_bands_; }
  const std::vector<int8_t>& staticBands() const { return static_bands_; }
  const std::vector<int8_t>& dynamicBands() const { return dynamic_bands_; }
  const std::vector<int8_t>& binary() const { return binary_; }

  size_t activeDynamicCells() const { return active_.size(); }
  /*! Cells whose state the last update changed (the steady free ones are not counted). */
  size_t touchedLastUpdate() const { return touched_.size(); }
  double lastStamp() const { return stamp_s_; }

private:
  //! The per-cell state an observation changes, kept together: one cache line access per cell.
  struct CellState
  {
    float static_logodds = 0.0f;
    float dynamic_prob = 0.0f;
    uint32_t touched_in = 0;  //!< id of the last update that observed the cell
    uint8_t observed = 0;
    uint8_t active = 0;    //!< listed in active_ (dynamic_prob > 0)
    uint8_t ever_hit = 0;  //!< an echo has ever fallen in the cell
  };
  //! What a beam passing through a cell does there (free_state_), one byte per cell: the test
  //! that almost every beam step ends with.
  enum FreeState : uint8_t
  {
    kFreeUpdates = 0,        //!< not yet observed in this update, a miss changes it
    kSteadyFree = 1,         //!< clamped free, not dynamic: a miss changes nothing
    kObservedFree = 2,       //!< already observed in this update (only the first counts)
    kObservedStructure = 3,  //!< already observed in this update, and staticOccupied()
  };
  template <bool kStopAtStructure>
  void freeAlongRay(double x0, double y0, double x1, double y1);
  void applyFree(size_t cell);
  inline bool markTouched(size_t cell);
  inline void markObserved(size_t cell);
  uint8_t stateBetweenUpdates(size_t cell) const;
  /*! pred(c) for some cell c within n cells (Chebyshev) of `cell`, clipped to the grid. */
  template <typename Pred>
  bool anyWithin(size_t cell, int n, Pred pred) const;
  bool nearStaticStructure(size_t cell) const;
  bool hitRecentlyNear(size_t cell) const;
  inline void decayTo(CellState& c, size_t cell);
  void refreshExports(size_t cell);
  void activate(size_t cell);

  GridGeometry geometry_;
  DynamicGridParams params_;
  ProbabilityBands bands_;
  // log-odds constants
  float l_hit_, l_miss_, l_slow_hit_, l_min_, l_max_, l_free_threshold_, l_binary_;
  float l_band_edges_[4];  //!< Table 1 band edges in log-odds, to band without exp()

  int8_t bandOfLogOdds(float l) const;

  std::vector<CellState> cells_;
  std::vector<double> dynamic_stamp_s_;  //!< time dynamic_prob refers to (only kept while > 0)
  std::vector<double> last_hit_s_;       //!< time of the cell's last echo (-inf: none; +inf: map prior)
  std::vector<uint8_t> free_state_;      //!< FreeState per cell (kSteadyFree set by refreshExports)
  std::vector<uint32_t> active_;         //!< cells with dynamic_prob > 0
  std::vector<uint32_t> touched_;        //!< cells observed in the current update
  bool in_update_ = false;               //!< between beginUpdate() and endUpdate()
  std::vector<uint32_t> prior_update_;   //!< seedStatic: update id + 1 at seeding, 0 = not seeded (lazy)
  uint32_t update_id_ = 0;
  double stamp_s_ = 0.0;

  std::vector<int8_t> total_bands_, static_bands_, dynamic_bands_, binary_;
};

inline bool DynamicOccupancyGrid::markTouched(size_t cell)
{
  CellState& c = cells_[cell];
  if (c.touched_in == update_id_)
    return false;
  c.touched_in = update_id_;
  touched_.push_back(static_cast<uint32_t>(cell));
  return true;
}

inline void DynamicOccupancyGrid::markObserved(size_t cell)
{
  free_state_[cell] = cells_[cell].static_logodds >= l_band_edges_[3] ? kObservedStructure : kObservedFree;
}

inline void DynamicOccupancyGrid::decayTo(CellState& c, size_t cell)
{
  if (c.dynamic_prob > 0.0f)
  {
    const double dt = stamp_s_ - dynamic_stamp_s_[cell];
    if (dt > 0.0)
      c.dynamic_prob *= static_cast<float>(std::exp(-dt / params_.dynamic_decay_time_s));
    dynamic_stamp_s_[cell] = stamp_s_;
  }
}

inline bool DynamicOccupancyGrid::hitIsMotion(size_t cell) const
{
  const CellState& c = cells_[cell];
  return c.dynamic_prob >= params_.dynamic_keep_threshold ||
         (c.observed && c.static_logodds < l_free_threshold_ && !nearStaticStructure(cell));
}

inline void DynamicOccupancyGrid::observeHit(size_t cell, EchoContext context)
{
  if (!markTouched(cell))
    return;
  CellState& c = cells_[cell];
  decayTo(c, cell);
  // (On a mover, a cell never observed is still judged alone: what emerges from a shadow may be
  // structure as well as the mover.)
  const bool on_mover = context == EchoContext::kOnMover && c.observed;
  // (Short-circuited: hitIsMotion() looks at the neighbours, only where it decides.)
  if (on_mover || (context == EchoContext::kLone ? c.dynamic_prob >= params_.dynamic_keep_threshold :
                                                   context != EchoContext::kOnStructure && hitIsMotion(cell)))
  {
    if (c.dynamic_prob == 0.0f)
      dynamic_stamp_s_[cell] = stamp_s_;
    c.dynamic_prob = 1.0f - (1.0f - c.dynamic_prob) * (1.0f - static_cast<float>(params_.dynamic_hit_probability));
    activate(cell);
    c.static_logodds = std::min(c.static_logodds + l_slow_hit_, l_max_);
  }
  else
  {
    c.static_logodds = std::min(c.static_logodds + l_hit_, l_max_);
  }
  c.observed = 1;
  c.ever_hit = 1;
  if (last_hit_s_[cell] < stamp_s_)  // (a map prior's +inf stays)
    last_hit_s_[cell] = stamp_s_;
  markObserved(cell);
}

inline void DynamicOccupancyGrid::observeFree(size_t cell)
{
  // Steady free cells (another miss changes nothing) and cells observed already in this update
  // are left alone; most beam steps of a scan end at this one-byte test.
  if (free_state_[cell] == kFreeUpdates)
    applyFree(cell);
}

}  // namespace v2x_perception
