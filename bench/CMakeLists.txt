find_package(benchmark REQUIRED)
add_executable(bench_sim bench_sim.cpp)
target_link_libraries(bench_sim PRIVATE btfkit_sim btfkit_core benchmark::benchmark)

find_package(OpenCV REQUIRED COMPONENTS core calib3d)
add_executable(rectify_accuracy rectify_accuracy.cpp)
target_link_libraries(rectify_accuracy PRIVATE btfkit_rectify btfkit_core opencv_core opencv_calib3d)
add_executable(bench_rectify bench_rectify.cpp)
target_link_libraries(bench_rectify PRIVATE btfkit_rectify btfkit_sim btfkit_core benchmark::benchmark)
