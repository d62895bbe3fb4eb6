defrecon_module(report
  SOURCES html.cc svg_plot.cc mesh_script.cc report_pages.cc batch_report.cc
  DEPS defrecon_reconstruction defrecon_results defrecon_objectdb defrecon_imageio
       opencv_imgproc)

# The report's web assets, where FindReportAssets looks: <bin>/../share/defrecon/report in the
# build tree as in an installation. three.js's classic build and its OrbitControls come from
# npm (web/package.json, pinned by web/package-lock.json, which names no registry: web/.npmrc),
# installed by 'npm ci' into <build>/report-web (with playwright-core, the browser test's
# driver); the viewer and the style sheet are web/'s own.
set(web_source ${CMAKE_CURRENT_SOURCE_DIR}/web)
set(web_build ${CMAKE_BINARY_DIR}/report-web)
set(assets ${CMAKE_BINARY_DIR}/share/defrecon/report)
set(own_assets ${assets}/viewer.js ${assets}/report.css)
add_custom_command(OUTPUT ${own_assets}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${assets}
  COMMAND ${CMAKE_COMMAND} -E copy ${web_source}/viewer.js ${web_source}/report.css ${assets}
  DEPENDS ${web_source}/viewer.js ${web_source}/report.css
  COMMENT "Report viewer and style sheet"
  VERBATIM)
find_program(NPM npm)
if(NPM)
  set(three ${web_build}/node_modules/three)
  set(npm_assets ${assets}/three.min.js ${assets}/OrbitControls.js ${assets}/three-LICENSE)
  file(MAKE_DIRECTORY ${web_build})
  add_custom_command(OUTPUT ${web_build}/npm-ci.stamp
    COMMAND ${CMAKE_COMMAND} -E copy ${web_source}/package.json ${web_source}/package-lock.json
            ${web_source}/.npmrc ${web_build}
    COMMAND ${NPM} ci --no-audit --no-fund --loglevel=error
    COMMAND ${CMAKE_COMMAND} -E touch ${web_build}/npm-ci.stamp
    WORKING_DIRECTORY ${web_build}
    DEPENDS ${web_source}/package.json ${web_source}/package-lock.json ${web_source}/.npmrc
    COMMENT "npm ci: three.js for the report (lib/report/web)"
    VERBATIM)
  add_custom_command(OUTPUT ${npm_assets}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${assets}
    COMMAND ${CMAKE_COMMAND} -E copy ${three}/build/three.min.js
            ${three}/examples/js/controls/OrbitControls.js ${assets}
    COMMAND ${CMAKE_COMMAND} -E copy ${three}/LICENSE ${assets}/three-LICENSE
    DEPENDS ${web_build}/npm-ci.stamp
    COMMENT "three.js into ${assets}"
    VERBATIM)
else()
  message(WARNING "npm not found: the report tool will miss three.js (make deps installs npm)")
endif()
add_custom_target(report_web ALL DEPENDS ${own_assets} ${npm_assets})
install(DIRECTORY ${assets}/ DESTINATION share/defrecon/report)
