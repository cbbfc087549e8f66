cmake_minimum_required(VERSION 3.25)
# Makes the AVX-512 kernel objects into one object that cannot leak AVX-512 code into the
# baseline (server/CMakeLists.txt, render/kernels/kernel_isa.h):
#   1. ld -r --force-group-allocation: one relocatable object, COMDAT groups dissolved, so
#      its inline functions and template instantiations are plain definitions;
#   2. objcopy --keep-global-symbol: every definition local but the entry tables;
#   3. function-local statics of inline functions (GNU unique data, which objcopy does not
#      localize) made weak, so they stay shared with the baseline's copies as the language
#      requires; they are data, not code;
#   4. checks: no dynamic initializers (they would run before main, on any CPU) and no other
#      global definition.
# Arguments: -DLINKER -DOBJCOPY -DREADELF -DOUTPUT -DENTRIES=a;b -DINPUTS=x.o;y.o
foreach(v LINKER OBJCOPY READELF OUTPUT ENTRIES INPUTS)
  if(NOT DEFINED ${v})
    message(FATAL_ERROR "isa_object.cmake needs -D${v}")
  endif()
endforeach()
string(REPLACE "," ";" ENTRIES "${ENTRIES}")
string(REPLACE "," ";" INPUTS "${INPUTS}")

function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${ARGN} failed: ${err}")
  endif()
  set(run_out "${out}" PARENT_SCOPE)
endfunction()

run(${LINKER} -r --force-group-allocation -o ${OUTPUT}.partial.o ${INPUTS})
set(keep)
foreach(e IN LISTS ENTRIES)
  list(APPEND keep --keep-global-symbol=${e})
endforeach()
run(${OBJCOPY} ${keep} ${OUTPUT}.partial.o ${OUTPUT}.local.o)

run(${READELF} -sW ${OUTPUT}.local.o)
string(REPLACE "\n" ";" lines "${run_out}")
set(weaken)
foreach(line IN LISTS lines)
  # Defined (section index a number, not UND) symbols that are not local.
  if(line MATCHES " ([A-Z]+) +(GLOBAL|WEAK|UNIQUE) +[A-Z]+ +([0-9]+) +([^ ]+)$")
    set(type "${CMAKE_MATCH_1}")
    set(bind "${CMAKE_MATCH_2}")
    set(name "${CMAKE_MATCH_4}")
    if(bind STREQUAL "UNIQUE" AND type STREQUAL "OBJECT")
      list(APPEND weaken --weaken-symbol=${name})
    elseif(NOT name IN_LIST ENTRIES)
      message(FATAL_ERROR "${OUTPUT} defines the global symbol ${name}: only the entry tables may be global")
    endif()
  endif()
endforeach()
run(${OBJCOPY} ${weaken} ${OUTPUT}.local.o ${OUTPUT})

run(${READELF} -SW ${OUTPUT})
if(run_out MATCHES "\\.init_array|\\.ctors")
  message(FATAL_ERROR "${OUTPUT} has dynamic initializers (.init_array): a kernel source defines a global with "
                      "a constructor, which would run AVX-512 code before main; make it constexpr or function-local")
endif()
file(REMOVE ${OUTPUT}.partial.o ${OUTPUT}.local.o)
