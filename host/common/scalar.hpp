// scalar.hpp: conversion of one stored scalar of any ScalarType to and from double.
#pragma once
#include <cstdint>
#include <simfilter/cloud.hpp>

namespace simfilter {

/// Value of type t at p (native byte order) as double (exact but for 64-bit integers > 2^53).
double scalar_to_double(ScalarType t, const std::uint8_t* p);
/// Store v as type t at p (native byte order): integers rounded and clamped to the type's range,
/// NaN stored as 0; floats converted.
void store_scalar(ScalarType t, double v, std::uint8_t* p);

}  // namespace simfilter
