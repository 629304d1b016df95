#pragma once
/// @file
/// Umbrella header: everything a user of cdpm's public API needs.
#include "cdpm/core/error.hpp"
#include "cdpm/geometry/pose.hpp"
#include "cdpm/model/case.hpp"
#include "cdpm/cables/cable_span.hpp"
#include "cdpm/statics/static_model.hpp"
#include "cdpm/statics/tension_distribution.hpp"
#include "cdpm/statics/inverse_statics.hpp"
#include "cdpm/statics/stiffness.hpp"
#include "cdpm/io/case_reader.hpp"
#include "cdpm/io/csv.hpp"
#include "cdpm/io/json.hpp"
