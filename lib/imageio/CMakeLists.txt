# JPEG, PNG and TIFF through libjpeg-turbo, libpng and libtiff directly: OpenCV's imgcodecs links GDAL and
# with it some 130 shared libraries, which cost every tool process ~55 ms to start.
find_package(JPEG REQUIRED)
find_package(PNG REQUIRED)
find_package(TIFF REQUIRED)
defrecon_module(imageio
  SOURCES image_io.cc
  DEPS defrecon_util opencv_core opencv_imgproc JPEG::JPEG PNG::PNG TIFF::TIFF)
