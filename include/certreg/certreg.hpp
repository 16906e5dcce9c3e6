#pragma once

// The core library: correspondences to a certified pose. The tools (files, synthetic problems,
// scenes, the independent check) are certreg::tools, under certreg/tools/.

#include "certreg/correspondence.hpp"
#include "certreg/quadratic_form.hpp"
#include "certreg/registration.hpp"
#include "certreg/relaxation.hpp"
#include "certreg/robust_registration.hpp"
#include "certreg/sdp_solver.hpp"
#include "certreg/so3.hpp"
#include "certreg/version.hpp"
