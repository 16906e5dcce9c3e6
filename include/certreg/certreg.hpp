#pragma once

#include "certreg/correspondence.hpp"
#include "certreg/correspondence_file.hpp"
#include "certreg/quadratic_form.hpp"
#include "certreg/registration.hpp"
#include "certreg/relaxation.hpp"
#include "certreg/scene.hpp"
#include "certreg/sdp_solver.hpp"
#include "certreg/so3.hpp"
#include "certreg/synthetic.hpp"
#include "certreg/verify.hpp"
#include "certreg/version.hpp"
