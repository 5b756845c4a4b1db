// C1, the capstan, at a quarter turn (label slow: about 15 s each). The half turns, frictionless
// and at mu = 0.1, 0.3, are in test_contact_validation.cpp.
#include <gtest/gtest.h>

#include <numbers>

#include "support/capstan.hpp"

namespace entangle::validation {
namespace {

TEST(CapstanSlow, QuarterTurnMu01) {
  CapstanCase c;
  c.wrap = std::numbers::pi / 2;
  c.friction = 0.1;
  expect_capstan(c);
}

TEST(CapstanSlow, QuarterTurnMu03) {
  CapstanCase c;
  c.wrap = std::numbers::pi / 2;
  c.friction = 0.3;
  expect_capstan(c);
}

} // namespace
} // namespace entangle::validation
