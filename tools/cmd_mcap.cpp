// The command lines of `ugvreg export-mcap` (cmd_export_mcap.cpp) and `ugvreg import-mcap`
// (cmd_import_mcap.cpp).
#include "cmd_mcap.hpp"

#include <memory>

#include "command.hpp"

namespace ugvreg {

void add_mcap_commands(CLI::App& app) {
  auto ea = std::make_shared<ExportMcapArgs>();
  auto* ex = app.add_subcommand(
      "export-mcap",
      "Write a dataset as a ROS 2 bag (MCAP) for Foxglove and rosbag2 (docs/INTEROP.md)");
  ex->add_option("--dataset", ea->dataset, "Dataset folder")
      ->required()
      ->check(CLI::ExistingDirectory);
  ex->add_option("--out", ea->out, "The bag to write (.mcap)")->required();
  ex->add_option("--estimates", ea->estimates, "A localizer's estimates.csv, as /ugvreg/estimate")
      ->check(CLI::ExistingFile);
  ex->add_option("--compression", ea->compression, "Chunk compression: zstd (default), lz4 or none")
      ->check(CLI::IsMember({"zstd", "lz4", "none"}));
  ex->add_flag("--overwrite", ea->overwrite, "Replace an existing --out file");
  ex->callback([ea] { run_command([&] { return cmd_export_mcap(*ea); }); });

  auto ia = std::make_shared<ImportMcapArgs>();
  auto* im = app.add_subcommand(
      "import-mcap", "Turn a ROS 2 bag (MCAP, CDR) into a dataset's sensor/ (docs/INTEROP.md)");
  im->add_option("--mcap", ia->mcap, "The bag (.mcap)")->required()->check(CLI::ExistingFile);
  im->add_option("--out", ia->out, "Dataset folder to write (its sensor/)");
  auto* camera = im->add_option("--camera-topic", ia->camera_topic,
                                "Image or CompressedImage topic (default /camera/image_raw, else "
                                "/camera/image_raw/compressed; '' for none)");
  im->add_option("--lidar-topic", ia->lidar_topic, "PointCloud2 topic (default /velodyne_points)");
  auto* odom = im->add_option("--odom-topic", ia->odom_topic,
                              "nav_msgs/Odometry (or TFMessage) topic of the robot's GPS-free "
                              "odometry/SLAM (default /odom, else odom -> base on /tf)");
  im->add_option("--base-frame", ia->base_frame,
                 "The robot's base frame, on the ground (default base_link)");
  im->add_option("--every", ia->every, "Keep every n-th scan (10 Hz -> 1 Hz: 10)");
  im->add_option(
        "--aerial", ia->aerial,
        "Folder with the UAV map (map.yaml, orthophoto.png, dem.tiff) to put in sensor/aerial")
      ->check(CLI::ExistingDirectory);
  im->add_flag("--list", ia->list,
               "Print the bag's topics, types and message counts; write nothing");
  im->add_flag("--overwrite", ia->overwrite,
               "Replace a non-empty --out that ugvreg import-mcap did not write");
  im->callback([ia, camera, odom] {
    ia->camera_given = camera->count() > 0;
    ia->odom_given = odom->count() > 0;
    if (!ia->list && ia->out.empty()) throw CLI::RequiredError("--out (or --list)");
    run_command([&] { return cmd_import_mcap(*ia); });
  });
}

}  // namespace ugvreg
