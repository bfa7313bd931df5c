#!/usr/bin/env bash
# Prints the --set options of the exact bench: the added error sources off
# (those beyond the grasp, the arm's repeatability and the tissue's
# deformation; the scenario's AddedErrorSources()), for the study scripts.
for e in robot_accuracy servo_tracking scanner_geometry group_index needle_manufacture needle_load tissue_settling wound_variation; do
  printf ' --set errors.%s=false' "$e"
done
