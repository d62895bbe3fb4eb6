// camera.yml, OpenCV's YAML or XML calibration file (geometry/camera.h).
#include "fuzz_target.h"
#include "geometry/camera.h"

namespace defrecon::fuzz {

void FuzzInput(const uint8_t* data, size_t size) {
  ReadOpenCvCamera(WriteInput("camera.yml", data, size));
}

}  // namespace defrecon::fuzz
