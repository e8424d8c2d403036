// The `kerf` subcommands. Each RunX(argc, argv) parses its own options (argv[0]
// is the subcommand name) and returns the process exit code; tests call them
// directly. One file per command: cmd_<name>.cc.
#pragma once

namespace kerf::cli {

int RunSynth(int argc, char** argv);        // tools/kerf/cmd_synth.cc
int RunCalibrate(int argc, char** argv);    // cmd_calibrate.cc
int RunDetect(int argc, char** argv);       // cmd_detect.cc
int RunStripes(int argc, char** argv);      // cmd_stripes.cc
int RunMap(int argc, char** argv);          // cmd_map.cc (map, info, export, import, merge)
int RunTrack(int argc, char** argv);        // cmd_track.cc
int RunReconstruct(int argc, char** argv);  // cmd_reconstruct.cc
int RunEvalMesh(int argc, char** argv);     // cmd_eval_mesh.cc   (kerf eval mesh)
int RunEvalPoses(int argc, char** argv);    // cmd_eval_poses.cc  (kerf eval poses)
int RunMaps(int argc, char** argv);         // cmd_maps.cc  (the per-beam store)
int RunWatch(int argc, char** argv);        // cmd_watch.cc (client SDK example)
int RunRequest(int argc, char** argv);      // cmd_request.cc (one request to kerfd)
int RunBench(int argc, char** argv);        // cmd_bench.cc
int RunRecord(int argc, char** argv);       // cmd_record.cc (a session into a ROS 2 bag)
int RunReplay(int argc, char** argv);       // cmd_replay.cc (a bag back onto DDS)
int RunBag(int argc, char** argv);          // cmd_bag.cc (kerf bag info)

}  // namespace kerf::cli
