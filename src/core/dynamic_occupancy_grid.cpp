#include "v2x_perception/core/dynamic_occupancy_grid.hpp"

// STL
#include <sstream>
#include <stdexcept>

// v2x_perception
#include "v2x_perception/core/log_odds.hpp"

namespace v2x_perception
{
namespace
{
bool isProbability(double p) { return p > 0.0 && p < 1.0; }
}  // namespace

std::string DynamicGridParams::validate() const
{
  std::ostringstream err;
  auto check = [&err](bool ok, const char* what) {
    if (!ok && err.tellp() == 0)
      err << what;
  };
  check(isProbability(static_hit_probability) && static_hit_probability > 0.5,
        "static_hit_probability must lie in (0.5, 1)");
  check(isProbability(static_miss_probability) && static_miss_probability < 0.5,
        "static_miss_probability must lie in (0, 0.5)");
  check(isProbability(static_slow_hit_probability) && static_slow_hit_probability >= 0.5,
        "static_slow_hit_probability must lie in [0.5, 1)");
  check(isProbability(static_min_probability) && static_min_probability < ProbabilityBands::kLowerEdge,
        "static_min_probability must lie in (0, 0.1) so that free cells reach the free band");
  check(isProbability(static_max_probability) && static_max_probability >= ProbabilityBands::kCertainEdge,
        "static_max_probability must lie in [0.75, 1) so that walls reach band 100");
  check(static_free_threshold > static_min_probability && static_free_threshold < 0.5,
        "static_free_threshold must lie in (static_min_probability, 0.5)");
  check(isProbability(dynamic_hit_probability), "dynamic_hit_probability must lie in (0, 1)");
  check(dynamic_free_factor >= 0.0 && dynamic_free_factor < 1.0, "dynamic_free_factor must lie in [0, 1)");
  check(dynamic_decay_time_s > 0.0 && std::isfinite(dynamic_decay_time_s), "dynamic_decay_time_s must be > 0");
  check(dynamic_keep_threshold > 0.0 && dynamic_keep_threshold < 1.0, "dynamic_keep_threshold must lie in (0, 1)");
  check(dynamic_min_probability > 0.0 && dynamic_min_probability < ProbabilityBands::kLowerEdge,
        "dynamic_min_probability must lie in (0, 0.1)");
  check(isProbability(binary_occupied_threshold), "binary_occupied_threshold must lie in (0, 1)");
  return err.str();
}

DynamicOccupancyGrid::DynamicOccupancyGrid(const GridGeometry& geometry, const DynamicGridParams& params)
  : geometry_(geometry), params_(params), bands_(params.free_as_unknown)
{
  if (!geometry_.valid())
    throw std::invalid_argument("DynamicOccupancyGrid: grid geometry must have a positive size and resolution");
  const std::string err = params_.validate();
  if (!err.empty())
    throw std::invalid_argument("DynamicOccupancyGrid: " + err);
  l_hit_ = static_cast<float>(logOdds(params_.static_hit_probability));
  l_miss_ = static_cast<float>(logOdds(params_.static_miss_probability));
  l_slow_hit_ = static_cast<float>(logOdds(params_.static_slow_hit_probability));
  l_min_ = static_cast<float>(logOdds(params_.static_min_probability));
  l_max_ = static_cast<float>(logOdds(params_.static_max_probability));
  l_free_threshold_ = static_cast<float>(logOdds(params_.static_free_threshold));

  const size_t n = geometry_.size();
  static_logodds_.assign(n, 0.0f);
  observed_.assign(n, 0);
  dynamic_prob_.assign(n, 0.0f);
  dynamic_stamp_s_.assign(n, 0.0);
  in_active_.assign(n, 0);
  touched_mark_.assign(n, 0);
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
    std::fill(touched_mark_.begin(), touched_mark_.end(), 0);
    update_id_ = 1;
  }
  touched_.clear();
}

void DynamicOccupancyGrid::activate(size_t cell)
{
  if (!in_active_[cell])
  {
    in_active_[cell] = 1;
    active_.push_back(static_cast<uint32_t>(cell));
  }
}

void DynamicOccupancyGrid::endUpdate()
{
  for (size_t i = 0; i < active_.size();)
  {
    const size_t cell = active_[i];
    decayTo(cell);
    if (dynamic_prob_[cell] < params_.dynamic_min_probability)
    {
      dynamic_prob_[cell] = 0.0f;
      in_active_[cell] = 0;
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
    refreshExports(cell);
}

float DynamicOccupancyGrid::staticProbability(size_t cell) const
{
  return observed_[cell] ? probability(static_logodds_[cell]) : 0.5f;
}

float DynamicOccupancyGrid::totalProbability(size_t cell) const
{
  return 1.0f - (1.0f - staticProbability(cell)) * (1.0f - dynamic_prob_[cell]);
}

void DynamicOccupancyGrid::refreshExports(size_t cell)
{
  if (!observed_[cell])
    return;  // stays -1 everywhere
  const float ps = probability(static_logodds_[cell]);
  const float pd = dynamic_prob_[cell];
  const float total = 1.0f - (1.0f - ps) * (1.0f - pd);
  static_bands_[cell] = bands_.quantize(ps);
  dynamic_bands_[cell] = bands_.quantize(pd);
  total_bands_[cell] = bands_.quantize(total);
  binary_[cell] = total > params_.binary_occupied_threshold ? 100 : 0;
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
  shifted(static_logodds_, 0.0f);
  shifted(observed_, uint8_t{ 0 });
  shifted(dynamic_prob_, 0.0f);
  shifted(dynamic_stamp_s_, 0.0);
  shifted(in_active_, uint8_t{ 0 });
  shifted(total_bands_, ProbabilityBands::kUnknown);
  shifted(static_bands_, ProbabilityBands::kUnknown);
  shifted(dynamic_bands_, ProbabilityBands::kUnknown);
  shifted(binary_, ProbabilityBands::kUnknown);
  std::fill(touched_mark_.begin(), touched_mark_.end(), 0);
  touched_.clear();
  active_.clear();
  for (size_t i = 0; i < in_active_.size(); ++i)
    if (in_active_[i])
      active_.push_back(static_cast<uint32_t>(i));
  geometry_.origin_x_m += dx_cells * geometry_.resolution_m;
  geometry_.origin_y_m += dy_cells * geometry_.resolution_m;
}

}  // namespace v2x_perception
