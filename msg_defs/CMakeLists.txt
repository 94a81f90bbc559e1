cmake_minimum_required(VERSION 3.16)
project(cdpr_stability_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(builtin_interfaces REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/BoundaryKind.msg"
  "msg/BoundaryPolyline.msg"
  "msg/DomainDescription.msg"
  "msg/PlantConfiguration.msg"
  "msg/PlantState.msg"
  "msg/ReferenceVerdict.msg"
  "msg/StabilityMargin.msg"
  "srv/CheckReference.srv"
  DEPENDENCIES builtin_interfaces std_msgs geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()

# The PyPI wheels export *__rosidl_generator_py targets whose include dirs point at the
# Python of the machine that built them (/opt/python/...), which does not exist here and
# makes CMake's generate step fail. Point them at this interpreter's headers instead.
find_package(Python3 REQUIRED COMPONENTS Interpreter Development NumPy)
get_property(_imported_targets DIRECTORY PROPERTY IMPORTED_TARGETS)
foreach(_target IN LISTS _imported_targets)
  get_target_property(_dirs ${_target} INTERFACE_INCLUDE_DIRECTORIES)
  if(_dirs)
    set(_fixed "")
    set(_changed FALSE)
    foreach(_dir IN LISTS _dirs)
      if(_dir MATCHES "^/opt/python/" AND NOT EXISTS "${_dir}")
        list(APPEND _fixed ${Python3_INCLUDE_DIRS} ${Python3_NumPy_INCLUDE_DIRS})
        set(_changed TRUE)
      else()
        list(APPEND _fixed "${_dir}")
      endif()
    endforeach()
    if(_changed)
      list(REMOVE_DUPLICATES _fixed)
      set_target_properties(${_target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_fixed}")
    endif()
  endif()
endforeach()
