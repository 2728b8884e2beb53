// Part of occupancy_predictor.cpp (inside its anonymous namespace, after prediction_simd.inc):
// Gaussian windows: the exponential row recurrence, prefix sums, the 1D windows cut at
// kernel_radius_sigmas, and the sheared 2D Gaussian evaluated row by row into a dense layer.
//! The constants of gaussianRow() for one beta: exp(-32 beta), exp(-64 beta), exp(-128 beta).
struct RowDecay
{
  float beta = 0.0f, q32 = 0.0f, q64 = 0.0f, q128 = 0.0f;

  explicit RowDecay(double b = 0.0)
    : beta(static_cast<float>(b))
    , q32(static_cast<float>(std::exp(-32.0 * b)))
    , q64(static_cast<float>(std::exp(-64.0 * b)))
    , q128(static_cast<float>(std::exp(-128.0 * b)))
  {
  }
};

/*!
 * vals[k] = exp(a0 + k (a1 - beta k)) for k in [0, n) (written up to n rounded up to 8): the ratio
 * of cells k + 8 and k is itself geometric, so two interleaved chains of two multiplications give
 * eight cells; re-seeded from exact values every 64 cells so rounding cannot accumulate. Two
 * exponentials per seed: cells 0-3 and the ratio r of cells k + 4 and k; the ratio of k + 8 and
 * k is r^2 exp(-32 beta) (rows are short: the seeds are most of the cost).
 */
void gaussianRow(float a0, float a1, const RowDecay& decay, int n, float* vals)
{
  const V4f lane = { 0.0f, 1.0f, 2.0f, 3.0f };
  const float beta = decay.beta;
  for (int i = 0; i < n; i += 64)
  {
    const V4f k0 = lane + static_cast<float>(i);
    V4f p0 = exp4(a0 + k0 * (a1 - beta * k0));
    if (n - i <= 4)  // short rows (narrow kernels): seeds only
    {
      store4(vals + i, p0);
      return;
    }
    const V4f r4 = exp4(4.0f * a1 - beta * (8.0f * k0 + 16.0f));
    V4f p1 = p0 * r4;
    if (n - i <= 8)
    {
      store4(vals + i, p0);
      store4(vals + i + 4, p1);
      return;
    }
    V4f d0 = r4 * r4 * decay.q32, d1 = d0 * decay.q64;
    const int end = std::min(n, i + 64);
    for (int j = i; j < end; j += 8)
    {
      store4(vals + j, p0);
      store4(vals + j + 4, p1);
      p0 *= d0;
      p1 *= d1;
      d0 *= decay.q128;
      d1 *= decay.q128;
    }
  }
}

//! out[d] = v[0] + ... + v[d] for d in [0, n); returns the total (SSE2: a log-step scan of four
//! lanes plus the carry, instead of a chain of n dependent additions).
float prefixSum(const float* v, int n, float* out)
{
  int d = 0;
  float s = 0.0f;
#if defined(__SSE2__)
  __m128 carry = _mm_setzero_ps();
  for (; d + 4 <= n; d += 4)
  {
    __m128 x = _mm_loadu_ps(v + d);
    x = _mm_add_ps(x, _mm_castsi128_ps(_mm_slli_si128(_mm_castps_si128(x), 4)));
    x = _mm_add_ps(x, _mm_castsi128_ps(_mm_slli_si128(_mm_castps_si128(x), 8)));
    x = _mm_add_ps(x, carry);
    _mm_storeu_ps(out + d, x);
    carry = _mm_shuffle_ps(x, x, _MM_SHUFFLE(3, 3, 3, 3));
  }
  s = _mm_cvtss_f32(carry);
#endif
  for (; d < n; ++d)
    out[d] = (s += v[d]);
  return s;
}

/*!
 * A sampled 1D Gaussian of standard deviation sigma [cells] about a centre at offset phi in
 * [-1/2, 1/2] from cell 0: weights on the window u = -U..U (every cell within radius_sigmas
 * standard deviations of the centre), renormalised there, log w(u) = -beta u^2 + lambda u - log_norm.
 * The tilt lambda is chosen so that the discrete mean is exactly phi (a plain sampled Gaussian
 * cut asymmetrically about its centre has its mean pulled towards the window's centre, by
 * about 3 % of phi at 3 sigma): from the cumulants of the window's centred weights, lambda(phi)
 * and log_norm(phi) are odd and even polynomials (error below 1e-5 cells for sigma >= 0.8;
 * narrower windows are summed directly, untilted).
 */
struct Window1D
{
  int radius = 0;
  double beta = 0.0;
  bool series = false;
  double a1 = 0, a3 = 0, a5 = 0;          //!< lambda(phi) = a1 phi + a3 phi^3 + a5 phi^5
  double b0 = 0, b2 = 0, b4 = 0, b6 = 0;  //!< log_norm(phi) = b0 + b2 phi^2 + b4 phi^4 + b6 phi^6

  void init(double sigma, double radius_sigmas)
  {
    if (!(sigma >= 1e-3))
    {
      radius = 0;
      beta = 1e12;
      series = false;
      return;
    }
    radius = static_cast<int>(std::ceil(radius_sigmas * sigma + 0.5));
    beta = 0.5 / (sigma * sigma);
    series = sigma >= 0.8;
    if (!series)
      return;
    // Moments of exp(-beta u^2) on the window, by recurrence (two exp calls).
    double g = 1.0, ratio = std::exp(-beta), q = std::exp(-2.0 * beta);
    double m0 = 1.0, m2 = 0.0, m4 = 0.0, m6 = 0.0;
    for (int u = 1; u <= radius; ++u)
    {
      g *= ratio;
      ratio *= q;
      const double u2 = static_cast<double>(u) * u;
      m0 += 2.0 * g;
      m2 += 2.0 * g * u2;
      m4 += 2.0 * g * u2 * u2;
      m6 += 2.0 * g * u2 * u2 * u2;
    }
    const double e2 = m2 / m0, e4 = m4 / m0, e6 = m6 / m0;
    const double k2 = e2, k4 = e4 - 3.0 * e2 * e2, k6 = e6 - 15.0 * e4 * e2 + 30.0 * e2 * e2 * e2;
    // Invert K'(lambda) = k2 lambda + k4 lambda^3 / 6 + k6 lambda^5 / 120 = phi, then K(lambda(phi)).
    a1 = 1.0 / k2;
    const double a1_2 = a1 * a1, a1_3 = a1_2 * a1;
    a3 = -k4 * a1_3 / (6.0 * k2);
    a5 = -(0.5 * k4 * a1_2 * a3 + k6 * a1_3 * a1_2 / 120.0) / k2;
    b0 = std::log(m0);
    b2 = 0.5 / k2;
    b4 = k2 * a1 * a3 + k4 * a1_2 * a1_2 / 24.0;
    b6 = 0.5 * k2 * (a3 * a3 + 2.0 * a1 * a5) + k4 * a1_3 * a3 / 6.0 + k6 * a1_3 * a1_3 / 720.0;
  }

  void tilt(double phi, double& lambda, double& log_norm) const
  {
    if (radius == 0)
    {
      lambda = 0.0;
      log_norm = 0.0;
      return;
    }
    if (series)
    {
      const double p2 = phi * phi;
      lambda = phi * (a1 + p2 * (a3 + p2 * a5));
      log_norm = b0 + p2 * (b2 + p2 * (b4 + p2 * b6));
      return;
    }
    lambda = 2.0 * beta * phi;  // untilted: exp(-beta (u - phi)^2) up to a constant
    double top = -std::numeric_limits<double>::infinity();
    for (int u = -radius; u <= radius; ++u)
      top = std::max(top, -beta * u * u + lambda * u);
    double sum = 0.0;
    for (int u = -radius; u <= radius; ++u)
      sum += std::exp(-beta * u * u + lambda * u - top);
    log_norm = top + std::log(sum);
  }
};

//! The window's weights at phi = 0 (centred on a cell): out[k] = w(k - U), k in [0, 2U] (+ 7 written).
void windowValues(const Window1D& w, float* out)
{
  double lambda, log_norm;
  w.tilt(0.0, lambda, log_norm);
  const double u = w.radius, b = w.beta;
  gaussianRow(static_cast<float>(-b * u * u - log_norm), static_cast<float>(2.0 * b * u), RowDecay(b),
              2 * w.radius + 1, out);
}

//! One row of a Gaussian, clipped: cells [x0, x0 + n) of row y, log p(x0 + k) = a0 + k (a1 - beta k).
struct RowSpan
{
  int y = 0, x0 = 0, n = 0;
  float a0 = 0.0f, a1 = 0.0f;
};

/*!
 * A Gaussian of mass `mass` centred at (cx, cy) [cell indices; cell i spans [i, i + 1) around
 * i + 1/2, so the centre of cell i is at index i] with covariance cov [cells^2], factorised
 * along a sheared axis: the marginal over rows (variance cov_yy) times, per row, the conditional
 * over columns (variance cov_xx - cov_xy^2 / cov_yy) centred at cx + shear (y - cy).
 */
struct ShearedGaussian
{
  double log_mass = 0.0, cx = 0.0, cy = 0.0, shear = 0.0;
  int row0 = 0;  //!< cell nearest cy
  Window1D rows, cols;
  double row_lambda = 0.0, row_log_norm = 0.0;
  RowDecay decay;                 //!< of cols, for gaussianRow
  double half_inv_beta = 0.0;     //!< 1 / (2 beta) of cols
  double log_peak_bound = 0.0;    //!< >= max over a row of log p - log(row weight)

  void init(double mass, double centre_x, double centre_y, const Eigen::Matrix2d& cov, double radius_sigmas)
  {
    log_mass = std::log(mass);
    cx = centre_x;
    cy = centre_y;
    const double sxx = cov(0, 0) + 1e-9, syy = cov(1, 1) + 1e-9, sxy = 0.5 * (cov(0, 1) + cov(1, 0));
    rows.init(std::sqrt(syy), radius_sigmas);
    row0 = static_cast<int>(roundSym(cy));
    rows.tilt(cy - row0, row_lambda, row_log_norm);
    shear = sxy / syy;
    cols.init(std::sqrt(std::max(sxx - sxy * shear, 1e-9)), radius_sigmas);
    decay = RowDecay(cols.beta);
    half_inv_beta = 0.5 / cols.beta;
    // Peak of a row relative to its weight: lambda^2 / (4 beta) - log_norm, even in phi; the
    // largest of phi = 0 and 1/2 plus slack (only used to skip rows that cannot reach the cut).
    log_peak_bound = -std::numeric_limits<double>::infinity();
    for (double phi : { 0.0, 0.25, 0.5 })
    {
      double lambda, log_norm;
      cols.tilt(phi, lambda, log_norm);
      log_peak_bound = std::max(log_peak_bound, lambda * lambda / (4.0 * cols.beta) - log_norm);
    }
    log_peak_bound += 1e-3;
  }

  //! Rows [y0, y1] that can reach log_keep (the whole window when none can be excluded).
  void rowRange(double log_keep, int& y0, int& y1) const
  {
    y0 = row0 - rows.radius;
    y1 = row0 + rows.radius;
    // log w(v) = -beta v^2 + lambda v - log_norm >= log_keep - log_mass - log_peak_bound
    const double c = row_log_norm + log_keep - log_mass - log_peak_bound;
    const double disc = row_lambda * row_lambda - 4.0 * rows.beta * c;
    if (rows.radius == 0)
    {
      if (c > 0.0)
        y1 = y0 - 1;
      return;
    }
    if (disc < 0.0)
    {
      y1 = y0 - 1;
      return;
    }
    const double sq = std::sqrt(disc);
    y0 = std::max(y0, row0 + static_cast<int>(std::floor((row_lambda - sq) / (2.0 * rows.beta))));
    y1 = std::min(y1, row0 + static_cast<int>(std::ceil((row_lambda + sq) / (2.0 * rows.beta))));
  }

  //! Row y's cells with log p >= log_keep within [xmin, xmax]; false if there are none.
  bool row(int y, double log_keep, int xmin, int xmax, RowSpan& span) const
  {
    const int v = y - row0;
    if (v < -rows.radius || v > rows.radius)
      return false;
    const double log_w = -rows.beta * v * v + row_lambda * v - row_log_norm;
    const double xc = cx + shear * (y - cy);
    const double n0 = roundSym(xc);
    double lambda, log_norm;
    cols.tilt(xc - n0, lambda, log_norm);
    const double b = cols.beta;
    const double p0 = log_mass + log_w - log_norm;  // log p(u) = p0 + lambda u - b u^2, u = x - n0
    const double u_top = lambda * half_inv_beta, top = p0 + 0.5 * lambda * u_top;
    if (!(top >= log_keep))
      return false;
    const double h = std::sqrt((top - log_keep) * 2.0 * half_inv_beta);
    const int c0 = static_cast<int>(n0);
    // (u_top -+ h) is within the window radius + 1 of 0, so the int conversions cannot overflow
    const int ua = std::max(std::max(-cols.radius, ceilInt(std::max(u_top - h, -1e9))), xmin - c0);
    const int ub = std::min(std::min(cols.radius, floorInt(std::min(u_top + h, 1e9))), xmax - c0);
    if (ua > ub)
      return false;
    span.y = y;
    span.x0 = c0 + ua;
    span.n = ub - ua + 1;
    span.a0 = static_cast<float>(p0 + ua * (lambda - b * ua));
    span.a1 = static_cast<float>(lambda - 2.0 * b * ua);
    return true;
  }
};

//! Exact (unbanded) layers drop cells below e^-80: far below anything a float sum would notice.
constexpr double kLogFloor = -80.0;

/*!
 * The whole Gaussian as a dense layer (every row of its window, cells down to e^-80). pad extra
 * floats are allocated after the layer (read, never used, by the block-wise combine).
 */
void denseLayer(const ShearedGaussian& g, ObjectLayer& out, std::vector<RowSpan>& spans, size_t pad)
{
  spans.clear();
  const int big = std::numeric_limits<int>::max() / 4;
  int x0 = big, x1 = -big;
  RowSpan s;
  for (int y = g.row0 - g.rows.radius; y <= g.row0 + g.rows.radius; ++y)
    if (g.row(y, kLogFloor, -big, big, s))
    {
      spans.push_back(s);
      x0 = std::min(x0, s.x0);
      x1 = std::max(x1, s.x0 + s.n - 1);
    }
  out.probabilities.clear();
  if (spans.empty())
  {
    out.width = out.height = 0;
    return;
  }
  out.x0 = x0;
  out.y0 = spans.front().y;
  out.width = x1 - x0 + 1;
  out.height = spans.back().y - out.y0 + 1;
  // + 8: gaussianRow writes whole lanes past a row's end (into the next rows, cleared below)
  out.probabilities.assign(static_cast<size_t>(out.width) * out.height + 8 + pad, 0.0f);
  for (const RowSpan& r : spans)
    gaussianRow(r.a0, r.a1, g.decay, r.n,
                out.probabilities.data() + static_cast<size_t>(r.y - out.y0) * out.width + (r.x0 - x0));
  // Clear what lies outside the spans (lanes past a row's end landed there).
  size_t next = 0;
  for (int y = 0; y < out.height; ++y)
  {
    float* row = out.probabilities.data() + static_cast<size_t>(y) * out.width;
    if (next < spans.size() && spans[next].y == out.y0 + y)
    {
      const RowSpan& r = spans[next++];
      std::fill(row, row + (r.x0 - x0), 0.0f);
      std::fill(row + (r.x0 - x0) + r.n, row + out.width, 0.0f);
    }
    else
      std::fill(row, row + out.width, 0.0f);
  }
  std::fill(out.probabilities.end() - static_cast<std::ptrdiff_t>(8 + pad), out.probabilities.end(), 0.0f);
}
