#include "v2x_perception/core/binary_grid_converter.hpp"

// STL
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

// v2x_perception
#include "v2x_perception/core/log_odds.hpp"

namespace v2x_perception
{
namespace
{
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
}  // namespace

std::string BinaryGridParams::validate() const
{
  if (!isOpenProbability(occupied_probability) || occupied_probability <= 0.5)
    return "occupied_probability must lie in (0.5, 1)";
  if (!isOpenProbability(free_probability) || free_probability >= 0.5)
    return "free_probability must lie in (0, 0.5)";
  if (!isOpenProbability(min_probability) || min_probability > free_probability)
    return "min_probability must lie in (0, free_probability]";
  if (!isOpenProbability(max_probability) || max_probability < occupied_probability)
    return "max_probability must lie in [occupied_probability, 1)";
  if (!(spatial_sigma_m >= 0.0) || !std::isfinite(spatial_sigma_m))
    return "spatial_sigma_m must be >= 0";
  return "";
}

BinaryGridConverter::BinaryGridConverter(const BinaryGridParams& params)
  : params_(params), bands_model_(params.free_as_unknown)
{
  setParams(params);
}

void BinaryGridConverter::setParams(const BinaryGridParams& params)
{
  const std::string err = params.validate();
  if (!err.empty())
    throw std::invalid_argument("BinaryGridConverter: " + err);
  if (params.encoding != params_.encoding || params.free_as_unknown != params_.free_as_unknown ||
      params.compute_percent != params_.compute_percent)
    throw std::invalid_argument("BinaryGridConverter: encoding, free_as_unknown and compute_percent are fixed at load");
  params_ = params;
  l_occ_ = static_cast<float>(logOdds(params_.occupied_probability));
  l_free_ = static_cast<float>(logOdds(params_.free_probability));
  l_min_ = static_cast<float>(logOdds(params_.min_probability));
  l_max_ = static_cast<float>(logOdds(params_.max_probability));
}

std::string BinaryGridConverter::validate(const GridGeometry& g, const int8_t* data, size_t count) const
{
  std::ostringstream err;
  if (!g.valid())
    err << "invalid geometry (" << g.width << "x" << g.height << " at " << g.resolution_m << " m)";
  else if (count != g.size())
    err << count << " cells for " << g.width << "x" << g.height << " (expected " << g.size() << ")";
  if (!err.str().empty())
    return err.str();
  const bool ternary = params_.encoding == BinaryGridEncoding::kTernary;
  size_t bad = 0, first = 0;
  for (size_t i = 0; i < count; ++i)
  {
    const int8_t v = data[i];
    if (!(v == 100 || v == -1 || (ternary && v == 0)))
    {
      if (bad++ == 0)
        first = i;
    }
  }
  if (bad > 0)
    err << bad << " cells hold values other than " << (ternary ? "100 / 0 / -1" : "100 / -1 (paper encoding)")
        << ", the first " << static_cast<int>(data[first]) << " at index " << first
        << " (a probability grid? use the ternary encoding of a binary map)";
  return err.str();
}

float BinaryGridConverter::temporalProbability(size_t cell) const
{
  const float l = logodds_[cell];
  return std::isnan(l) ? kNaN : probability(l);
}

void BinaryGridConverter::carryOver(const GridGeometry& g)
{
  std::vector<float> next(g.size(), kNaN);
  if (!logodds_.empty())
  {
    const GridGeometry& o = geometry_;
    if (std::abs(o.resolution_m - g.resolution_m) < 1e-9 * g.resolution_m)
    {
      // Same resolution: an integer offset (Gmapping grows its map by whole cells).
      const int dx = static_cast<int>(std::lround((g.origin_x_m - o.origin_x_m) / g.resolution_m));
      const int dy = static_cast<int>(std::lround((g.origin_y_m - o.origin_y_m) / g.resolution_m));
      const int x0 = std::max(0, -dx), x1 = std::min(g.width, o.width - dx);
      for (int y = std::max(0, -dy); y < std::min(g.height, o.height - dy) && x0 < x1; ++y)
        std::copy_n(&logodds_[o.linear(x0 + dx, y + dy)], x1 - x0, &next[g.linear(x0, y)]);
    }
    else
    {
      // New resolution: nearest neighbour, each new cell takes the old cell holding its centre.
      for (int y = 0; y < g.height; ++y)
        for (int x = 0; x < g.width; ++x)
        {
          const CellIndex c = o.cellOf(g.centreX(x), g.centreY(y));
          if (o.contains(c))
            next[g.linear(x, y)] = logodds_[o.linear(c)];
        }
    }
  }
  logodds_.swap(next);
  geometry_ = g;
  bands_.assign(g.size(), ProbabilityBands::kUnknown);
  percent_.assign(g.size(), -1);
}

void BinaryGridConverter::update(const GridGeometry& g, const int8_t* data, size_t count)
{
  const std::string err = validate(g, data, count);
  if (!err.empty())
    throw std::invalid_argument("BinaryGridConverter: " + err);
  const GridGeometry& o = geometry_;
  if (logodds_.empty() || g.width != o.width || g.height != o.height || g.resolution_m != o.resolution_m ||
      g.origin_x_m != o.origin_x_m || g.origin_y_m != o.origin_y_m)
    carryOver(g);

  const bool paper = params_.encoding == BinaryGridEncoding::kPaper;
  for (size_t i = 0; i < count; ++i)
  {
    const int8_t v = data[i];
    float& l = logodds_[i];
    if (v == 100)
      l = std::min((std::isnan(l) ? 0.0f : l) + l_occ_, l_max_);
    else if (v == 0 || (paper && !std::isnan(l)))
      l = std::max((std::isnan(l) ? 0.0f : l) + l_free_, l_min_);
  }
  ++updates_;
  spread();
}

void BinaryGridConverter::spread()
{
  const GridGeometry& g = geometry_;
  const int w = g.width, h = g.height;
  const size_t n = g.size();
  const float l_source = static_cast<float>(logOdds(ProbabilityBands::kLowerEdge));

  // Sources: cells whose probability can lift a neighbour into a band (>= 0.1); their box.
  int bx0 = w, bx1 = -1, by0 = h, by1 = -1;
  for (int y = 0; y < h; ++y)
  {
    const float* row = &logodds_[static_cast<size_t>(y) * w];
    for (int x = 0; x < w; ++x)
      if (row[x] >= l_source)  // false for NaN
      {
        bx0 = std::min(bx0, x);
        bx1 = std::max(bx1, x);
        by0 = std::min(by0, y);
        by1 = std::max(by1, y);
      }
  }
  const double sigma_cells = params_.spatial_sigma_m / g.resolution_m;
  const int r = (sigma_cells > 0.0 && bx1 >= 0) ?
                    static_cast<int>(std::ceil(sigma_cells * std::sqrt(2.0 * std::log(1.0 / ProbabilityBands::kLowerEdge)))) :
                    0;
  std::vector<float> k(r + 1);
  for (int d = 0; d <= r; ++d)
    k[d] = static_cast<float>(std::exp(-0.5 * d * d / (sigma_cells * sigma_cells)));

  // Outside the spread window, the output is the cell's own estimate: banded from log-odds.
  const float e0 = l_source, e1 = static_cast<float>(logOdds(ProbabilityBands::kMediumEdge)),
              e2 = static_cast<float>(logOdds(ProbabilityBands::kHighEdge)),
              e3 = static_cast<float>(logOdds(ProbabilityBands::kCertainEdge));
  const int8_t free_value = bands_model_.quantize(0.0f);
  for (size_t i = 0; i < n; ++i)
  {
    const float l = logodds_[i];
    bands_[i] = std::isnan(l) ? ProbabilityBands::kUnknown :
                l >= e3       ? ProbabilityBands::kCertain :
                l >= e2       ? ProbabilityBands::kHigh :
                l >= e1       ? ProbabilityBands::kMedium :
                l >= e0       ? ProbabilityBands::kLow :
                                free_value;
  }
  if (params_.compute_percent)
    for (size_t i = 0; i < n; ++i)
      percent_[i] = std::isnan(logodds_[i]) ? -1 : static_cast<int8_t>(std::lround(100.0f * probability(logodds_[i])));
  if (bx1 < 0 || r == 0)
    return;

  // Separable max-product over the window [X0, X1] x [Y0, Y1] around the sources.
  const int X0 = std::max(0, bx0 - r), X1 = std::min(w - 1, bx1 + r);
  const int Y0 = std::max(0, by0 - r), Y1 = std::min(h - 1, by1 + r);
  const int W = X1 - X0 + 1, H = Y1 - Y0 + 1;
  row_pass_.assign(static_cast<size_t>(W) * H, 0.0f);
  std::vector<float> src(W);
  for (int y = by0; y <= by1; ++y)
  {
    const float* row = &logodds_[static_cast<size_t>(y) * w];
    bool any = false;
    for (int x = X0; x <= X1; ++x)
    {
      const float l = row[x];
      src[x - X0] = l >= l_source ? probability(l) : 0.0f;
      any |= src[x - X0] > 0.0f;
    }
    if (!any)
      continue;
    float* out = &row_pass_[static_cast<size_t>(y - Y0) * W];
    for (int x = 0; x < W; ++x)
    {
      const float p = src[x];
      if (p == 0.0f)
        continue;
      // Scatter form of the same max: each source lifts its neighbours.
      for (int d = -std::min(r, x); d <= std::min(r, W - 1 - x); ++d)
        out[x + d] = std::max(out[x + d], p * k[std::abs(d)]);
    }
  }
  // Column pass row by row, so the inner loop runs over contiguous memory.
  std::vector<float> m(W);
  for (int y = 0; y < H; ++y)
  {
    std::fill(m.begin(), m.end(), 0.0f);
    for (int d = -std::min(r, y); d <= std::min(r, H - 1 - y); ++d)
    {
      const float kd = k[std::abs(d)];
      const float* in = &row_pass_[static_cast<size_t>(y + d) * W];
      for (int x = 0; x < W; ++x)
        m[x] = std::max(m[x], in[x] * kd);
    }
    for (int x = 0; x < W; ++x)
    {
      if (m[x] < ProbabilityBands::kLowerEdge)
        continue;  // no band from the spread: the cell keeps its own value
      const size_t cell = g.linear(X0 + x, Y0 + y);
      const float own = std::isnan(logodds_[cell]) ? 0.0f : probability(logodds_[cell]);
      const float p = std::max(own, m[x]);
      bands_[cell] = bands_model_.quantize(p);
      if (params_.compute_percent)
        percent_[cell] = static_cast<int8_t>(std::lround(100.0f * p));
    }
  }
}

}  // namespace v2x_perception
