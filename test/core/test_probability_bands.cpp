#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "v2x_perception/core/probability_bands.hpp"

using v2x_perception::ProbabilityBands;

TEST(ProbabilityBands, table1EdgesAreInclusiveFromBelow)
{
  const ProbabilityBands bands;
  EXPECT_EQ(bands.quantize(0.0f), 0);
  EXPECT_EQ(bands.quantize(std::nextafter(0.1f, 0.0f)), 0);
  EXPECT_EQ(bands.quantize(0.1f), 20);
  EXPECT_EQ(bands.quantize(std::nextafter(0.2f, 0.0f)), 20);
  EXPECT_EQ(bands.quantize(0.2f), 40);
  EXPECT_EQ(bands.quantize(std::nextafter(0.4f, 0.0f)), 40);
  EXPECT_EQ(bands.quantize(0.4f), 70);
  EXPECT_EQ(bands.quantize(std::nextafter(0.75f, 0.0f)), 70);
  EXPECT_EQ(bands.quantize(0.75f), 100);
  EXPECT_EQ(bands.quantize(1.0f), 100);
}

TEST(ProbabilityBands, outOfRangeClampsAndNanIsUnknown)
{
  const ProbabilityBands bands;
  EXPECT_EQ(bands.quantize(-0.5f), 0);
  EXPECT_EQ(bands.quantize(1.5f), 100);
  EXPECT_EQ(bands.quantize(std::numeric_limits<float>::quiet_NaN()), -1);
  EXPECT_EQ(bands.quantize(std::numeric_limits<float>::infinity()), 100);
}

TEST(ProbabilityBands, freeAsUnknownExportsTable1Literally)
{
  const ProbabilityBands bands(true);
  EXPECT_EQ(bands.quantize(0.05f), -1);
  EXPECT_EQ(bands.quantize(0.1f), 20);
  EXPECT_EQ(bands.quantize(0.9f), 100);
}

TEST(ProbabilityBands, percentInput)
{
  const ProbabilityBands bands;
  EXPECT_EQ(bands.quantizePercent(-1), -1);
  EXPECT_EQ(bands.quantizePercent(9), 0);
  EXPECT_EQ(bands.quantizePercent(10), 20);
  EXPECT_EQ(bands.quantizePercent(20), 40);
  EXPECT_EQ(bands.quantizePercent(39), 40);
  EXPECT_EQ(bands.quantizePercent(40), 70);
  EXPECT_EQ(bands.quantizePercent(74), 70);
  EXPECT_EQ(bands.quantizePercent(75), 100);
  EXPECT_EQ(bands.quantizePercent(100), 100);
}

TEST(ProbabilityBands, colourNamesFollowTheCostmapScheme)
{
  EXPECT_EQ(ProbabilityBands::colourName(20), "blue");
  EXPECT_EQ(ProbabilityBands::colourName(40), "purple");
  EXPECT_EQ(ProbabilityBands::colourName(70), "red");
  EXPECT_EQ(ProbabilityBands::colourName(100), "pink");
  EXPECT_EQ(ProbabilityBands::colourName(0), "transparent");
  EXPECT_EQ(ProbabilityBands::colourName(-1), "teal-grey");
  EXPECT_EQ(ProbabilityBands::colourName(55), "invalid");
}

TEST(ProbabilityBands, lowerEdgeRoundTrips)
{
  const ProbabilityBands bands;
  for (int8_t v : { 0, 20, 40, 70, 100 })
    EXPECT_EQ(bands.quantize(ProbabilityBands::lowerEdge(v)), v);
  EXPECT_TRUE(std::isnan(ProbabilityBands::lowerEdge(-1)));
}

TEST(ProbabilityBands, centreReadsEachBandBackInsideItself)
{
  const ProbabilityBands bands;
  for (int8_t v : { ProbabilityBands::kFree, ProbabilityBands::kLow, ProbabilityBands::kMedium, ProbabilityBands::kHigh,
                    ProbabilityBands::kCertain })
    EXPECT_EQ(bands.quantize(ProbabilityBands::centre(v)), v) << int(v);
  EXPECT_FLOAT_EQ(ProbabilityBands::centre(ProbabilityBands::kHigh), 0.575f);
  EXPECT_TRUE(std::isnan(ProbabilityBands::centre(ProbabilityBands::kUnknown)));
  EXPECT_TRUE(std::isnan(ProbabilityBands::centre(55)));  // not a band value
}
