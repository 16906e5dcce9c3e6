# The independent reference the tests and `certreg soak` check certificates against: multi-start
# Levenberg-Marquardt on the 6-DoF pose with residuals straight from the correspondences.
add_library(certreg_oracle STATIC oracle.cpp)
target_include_directories(certreg_oracle PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(certreg_oracle PUBLIC certreg::tools PRIVATE certreg_warnings)
