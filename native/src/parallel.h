// Internal: when an OpenMP loop is worth its threads.
#pragma once

namespace tetdeform {

// Loops over fewer items run serially: waking the team costs more than they save, and on a
// busy machine (Blender has threads of its own) spinning threads slow everything down.
constexpr int kParallelMinimum = 4096;

}  // namespace tetdeform
