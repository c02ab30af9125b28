"""The town's option envs, one module per option family: `base` (start sampling from the
initiation set, termination in the termination set), `drive_straight`, `crossing` (the
turns and straight_through: from the stop line across a junction) and `lane_change`.
Their gymnasium ids and the name -> class table are in `town.learning`."""
