"""The park simulator: worlds as data files, a skid-steer robot, sensor models and energy."""
