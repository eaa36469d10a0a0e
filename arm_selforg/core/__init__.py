"""The ROS-free core: parameters, model, moving objects, following criterion, ensemble engine."""
