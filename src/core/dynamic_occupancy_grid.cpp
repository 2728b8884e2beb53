#include "v2x_perception/core/dynamic_occupancy_grid.hpp"

// STL
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

// v2x_perception
#include "v2x_perception/core/log_odds.hpp"
#include "v2x_perception/core/ray_traversal.hpp"

namespace v2x_perception
{
std::string DynamicGridParams::validate() const
{
  std::ostringstream err;
  auto check = [&err](bool ok, const char* what) {
    if (!ok && err.tellp() == 0)
      err << what;
  };
  check(isOpenProbability(static_hit_probability) && static_hit_probability > 0.5,
        "static_hit_probability must lie in (0.5, 1)");
  check(isOpenProbability(static_miss_probability) && static_miss_probability < 0.5,
        "static_miss_probability must lie in (0, 0.5)");
  check(isOpenProbability(static_slow_hit_probability) && static_slow_hit_probability >= 0.5,
        "static_slow_hit_probability must lie in [0.5, 1)");
  check(isOpenProbability(static_min_probability) && static_min_probability < ProbabilityBands::kLowerEdge,
        "static_min_probability must lie in (0, 0.1) so that free cells reach the free band");
  check(isOpenProbability(static_max_probability) && static_max_probability >= ProbabilityBands::kCertainEdge,
        "static_max_probability must lie in [0.75, 1) so that walls reach band 100");
  check(static_free_threshold > static_min_probability && static_free_threshold < 0.5,
        "static_free_threshold must lie in (static_min_probability, 0.5)");
  check(isOpenProbability(dynamic_hit_probability), "dynamic_hit_probability must lie in (0, 1)");
  check(dynamic_free_factor >= 0.0 && dynamic_free_factor < 1.0, "dynamic_free_factor must lie in [0, 1)");
  check(dynamic_decay_time_s > 0.0 && std::isfinite(dynamic_decay_time_s), "dynamic_decay_time_s must be > 0");
  check(isOpenProbability(dynamic_keep_threshold), "dynamic_keep_threshold must lie in (0, 1)");
  check(dynamic_min_probability > 0.0 && dynamic_min_probability < ProbabilityBands::kLowerEdge,
        "dynamic_min_probability must lie in (0, 0.1)");
  check(static_neighbourhood_cells >= 0 && static_neighbourhood_cells <= 5,
        "static_neighbourhood_cells must lie in [0, 5]");
  check(isOpenProbability(binary_occupied_threshold), "binary_occupied_threshold must lie in (0, 1)");
  check(dropout_hold_s >= 0.0 && std::isfinite(dropout_hold_s), "dropout_hold_s must be >= 0");
  return err.str();
}

void DynamicOccupancyGrid::setParams(const DynamicGridParams& params)
{
  const std::string err = params.validate();
  if (!err.empty())
    throw std::invalid_argument("DynamicOccupancyGrid: " + err);
  if (params.free_as_unknown != params_.free_as_unknown ||
      params.binary_occupied_threshold != params_.binary_occupied_threshold)
    throw std::invalid_argument("DynamicOccupancyGrid: free_as_unknown and binary_occupied_threshold are fixed at load");
  params_ = params;
  l_hit_ = static_cast<float>(logOdds(params_.static_hit_probability));
  l_miss_ = static_cast<float>(logOdds(params_.static_miss_probability));
  l_slow_hit_ = static_cast<float>(logOdds(params_.static_slow_hit_probability));
  l_min_ = static_cast<float>(logOdds(params_.static_min_probability));
  l_max_ = static_cast<float>(logOdds(params_.static_max_probability));
  l_free_threshold_ = static_cast<float>(logOdds(params_.static_free_threshold));
  l_binary_ = static_cast<float>(logOdds(params_.binary_occupied_threshold));
}

DynamicOccupancyGrid::DynamicOccupancyGrid(const GridGeometry& geometry, const DynamicGridParams& params)
  : geometry_(geometry), params_(params), bands_(params.free_as_unknown)
{
  if (!geometry_.valid())
    throw std::invalid_argument("DynamicOccupancyGrid: grid geometry must have a positive size and resolution");
  setParams(params);
  const float edges[4] = { ProbabilityBands::kLowerEdge, ProbabilityBands::kMediumEdge, ProbabilityBands::kHighEdge,
                           ProbabilityBands::kCertainEdge };
  for (int i = 0; i < 4; ++i)
    l_band_edges_[i] = static_cast<float>(logOdds(edges[i]));

  const size_t n = geometry_.size();
  cells_.assign(n, CellState());
  dynamic_stamp_s_.assign(n, 0.0);
  last_hit_s_.assign(n, -std::numeric_limits<double>::infinity());
  free_state_.assign(n, kFreeUpdates);
  total_bands_.assign(n, ProbabilityBands::kUnknown);
  static_bands_.assign(n, ProbabilityBands::kUnknown);
  dynamic_bands_.assign(n, ProbabilityBands::kUnknown);
  binary_.assign(n, ProbabilityBands::kUnknown);
}

void DynamicOccupancyGrid::beginUpdate(double stamp_s)
{
  // Time never runs backwards for the decay (out-of-order scans do not revive old evidence).
  stamp_s_ = std::max(stamp_s_, stamp_s);
  if (++update_id_ == 0)
  {
    for (CellState& c : cells_)
      c.touched_in = 0;
    update_id_ = 1;
  }
  // An update left without endUpdate(): its cells may be observed again (exports stay as they were).
  if (in_update_)
    for (const uint32_t cell : touched_)
      free_state_[cell] = stateBetweenUpdates(cell);
  in_update_ = true;
  touched_.clear();
}

uint8_t DynamicOccupancyGrid::stateBetweenUpdates(size_t cell) const
{
  const CellState& c = cells_[cell];
  return c.observed && c.static_logodds <= l_min_ && c.dynamic_prob == 0.0f ? kSteadyFree : kFreeUpdates;
}

void DynamicOccupancyGrid::applyFree(size_t cell)
{
  if (!markTouched(cell))
    return;
  CellState& c = cells_[cell];
  decayTo(c, cell);
  c.static_logodds = std::max(c.static_logodds + l_miss_, l_min_);
  c.dynamic_prob *= static_cast<float>(params_.dynamic_free_factor);
  c.observed = 1;
  markObserved(cell);
}

template <bool kStopAtStructure>
void DynamicOccupancyGrid::freeAlongRay(double x0, double y0, double x1, double y1)
{
  uint8_t* const state = free_state_.data();
  traverseRayLinear(x0, y0, x1, y1, geometry_.width, geometry_.height, [this, state](size_t cell) {
    const uint8_t s = state[cell];
    if (s == kFreeUpdates)
    {
      // (Structure without a recent echo near it: what stood there has gone; cleared.)
      if (kStopAtStructure && stopsNoReturnBeam(cell))
        return false;
      applyFree(cell);
      return true;
    }
    // Structure observed already in this update: the same rule (a ghost another beam cleared).
    return !kStopAtStructure || s != kObservedStructure || !stopsNoReturnBeam(cell);
  });
}

void DynamicOccupancyGrid::observeFreeAlongRay(double x0, double y0, double x1, double y1,
                                               bool stop_at_static_structure)
{
  if (stop_at_static_structure)
    freeAlongRay<true>(x0, y0, x1, y1);
  else
    freeAlongRay<false>(x0, y0, x1, y1);
}

template <typename Pred>
bool DynamicOccupancyGrid::anyWithin(size_t cell, int n, Pred pred) const
{
  const int w = geometry_.width, h = geometry_.height;
  const int cx = static_cast<int>(cell % w), cy = static_cast<int>(cell / w);
  for (int y = std::max(0, cy - n); y <= std::min(h - 1, cy + n); ++y)
    for (int x = std::max(0, cx - n); x <= std::min(w - 1, cx + n); ++x)
      if (pred(geometry_.linear(x, y)))
        return true;
  return false;
}

bool DynamicOccupancyGrid::nearStaticStructure(size_t cell) const
{
  const int n = params_.static_neighbourhood_cells;
  return n > 0 && anyWithin(cell, n, [this](size_t c) { return cells_[c].static_logodds > 0.0f; });
}

bool DynamicOccupancyGrid::hitRecentlyNear(size_t cell) const
{
  const double since = stamp_s_ - params_.dropout_hold_s;
  return anyWithin(cell, 1, [this, since](size_t c) { return last_hit_s_[c] >= since; });
}

void DynamicOccupancyGrid::activate(size_t cell)
{
  if (!cells_[cell].active)
  {
    cells_[cell].active = 1;
    active_.push_back(static_cast<uint32_t>(cell));
  }
}

void DynamicOccupancyGrid::endUpdate()
{
  for (size_t i = 0; i < active_.size();)
  {
    const size_t cell = active_[i];
    CellState& c = cells_[cell];
    decayTo(c, cell);
    if (c.dynamic_prob < params_.dynamic_min_probability)
    {
      c.dynamic_prob = 0.0f;
      c.active = 0;
      active_[i] = active_.back();
      active_.pop_back();
    }
    else
    {
      ++i;
    }
    refreshExports(cell);
  }
  for (const uint32_t cell : touched_)
    refreshExports(cell);  // also resets their free_state_ (touched cells are observed)
  in_update_ = false;
}

float DynamicOccupancyGrid::staticProbability(size_t cell) const
{
  return cells_[cell].observed ? probability(cells_[cell].static_logodds) : 0.5f;
}

float DynamicOccupancyGrid::totalProbability(size_t cell) const
{
  return 1.0f - (1.0f - staticProbability(cell)) * (1.0f - cells_[cell].dynamic_prob);
}

int8_t DynamicOccupancyGrid::bandOfLogOdds(float l) const
{
  // Same bands as ProbabilityBands::quantize(probability(l)); log-odds are monotonic in p.
  if (l >= l_band_edges_[3])
    return ProbabilityBands::kCertain;
  if (l >= l_band_edges_[2])
    return ProbabilityBands::kHigh;
  if (l >= l_band_edges_[1])
    return ProbabilityBands::kMedium;
  if (l >= l_band_edges_[0])
    return ProbabilityBands::kLow;
  return bands_.quantize(0.0f);
}

void DynamicOccupancyGrid::refreshExports(size_t cell)
{
  const CellState& c = cells_[cell];
  if (!c.observed)
    return;  // stays -1 everywhere
  const int8_t static_band = c.ever_hit ? bandOfLogOdds(c.static_logodds) : bands_.quantize(0.0f);
  static_bands_[cell] = static_band;
  free_state_[cell] = stateBetweenUpdates(cell);
  if (c.dynamic_prob == 0.0f)
  {
    // The common case (no moving object here): no exp() needed.
    dynamic_bands_[cell] = bands_.quantize(0.0f);
    total_bands_[cell] = static_band;
    binary_[cell] = (c.ever_hit && c.static_logodds > l_binary_) ? 100 : 0;
    return;
  }
  const float total = 1.0f - (1.0f - probability(c.static_logodds)) * (1.0f - c.dynamic_prob);
  dynamic_bands_[cell] = bands_.quantize(c.dynamic_prob);
  total_bands_[cell] = bands_.quantize(total);
  binary_[cell] = total > params_.binary_occupied_threshold ? 100 : 0;
}

size_t DynamicOccupancyGrid::seedStatic(const GridGeometry& map, const int8_t* map_cells, int occupied_percent,
                                        int free_percent)
{
  size_t seeded = 0;
  if (prior_update_.empty())
    prior_update_.assign(cells_.size(), 0);
  const uint32_t stamp = update_id_ + 1;
  for (int y = 0; y < geometry_.height; ++y)
  {
    // Compared as doubles: a map of a tiny resolution or a far origin gives values no int holds.
    const double fy = std::floor(map.toGridY(geometry_.centreY(y)));
    if (!(fy >= 0.0 && fy < map.height))
      continue;
    const int my = static_cast<int>(fy);
    for (int x = 0; x < geometry_.width; ++x)
    {
      const double fx = std::floor(map.toGridX(geometry_.centreX(x)));
      const size_t cell = geometry_.linear(x, y);
      CellState& c = cells_[cell];
      // Seedable: never observed, or seeded before and not observed by a scan since.
      const bool from_prior_only = prior_update_[cell] != 0 && c.touched_in < prior_update_[cell];
      if (!(fx >= 0.0 && fx < map.width) || (c.observed && !from_prior_only))
        continue;
      const int mx = static_cast<int>(fx);
      const int v = map_cells[map.linear(mx, my)];
      if (v >= occupied_percent)
      {
        c.static_logodds = l_max_;
        c.ever_hit = 1;
        last_hit_s_[cell] = std::numeric_limits<double>::infinity();
      }
      else if (v >= 0 && v < free_percent)
        c.static_logodds = l_min_;
      else
        continue;
      c.observed = 1;
      prior_update_[cell] = stamp;
      refreshExports(cell);
      ++seeded;
    }
  }
  return seeded;
}

void DynamicOccupancyGrid::shiftOrigin(int dx_cells, int dy_cells)
{
  if (dx_cells == 0 && dy_cells == 0)
    return;
  const int w = geometry_.width, h = geometry_.height;
  auto shifted = [&](auto& v, auto fill) {
    using V = std::decay_t<decltype(v)>;
    V out(v.size(), fill);
    for (int y = 0; y < h; ++y)
    {
      const int sy = y + dy_cells;
      if (sy < 0 || sy >= h)
        continue;
      for (int x = 0; x < w; ++x)
      {
        const int sx = x + dx_cells;
        if (sx >= 0 && sx < w)
          out[geometry_.linear(x, y)] = v[geometry_.linear(sx, sy)];
      }
    }
    v.swap(out);
  };
  shifted(cells_, CellState());
  shifted(dynamic_stamp_s_, 0.0);
  shifted(last_hit_s_, -std::numeric_limits<double>::infinity());
  shifted(free_state_, uint8_t{ kFreeUpdates });
  shifted(total_bands_, ProbabilityBands::kUnknown);
  shifted(static_bands_, ProbabilityBands::kUnknown);
  shifted(dynamic_bands_, ProbabilityBands::kUnknown);
  shifted(binary_, ProbabilityBands::kUnknown);
  std::fill(prior_update_.begin(), prior_update_.end(), 0u);  // touched_in restarts below
  touched_.clear();
  active_.clear();
  in_update_ = false;
  for (size_t i = 0; i < cells_.size(); ++i)
  {
    cells_[i].touched_in = 0;
    free_state_[i] = stateBetweenUpdates(i);
    if (cells_[i].active)
      active_.push_back(static_cast<uint32_t>(i));
  }
  geometry_.origin_x_m += dx_cells * geometry_.resolution_m;
  geometry_.origin_y_m += dy_cells * geometry_.resolution_m;
}

}  // namespace v2x_perception
