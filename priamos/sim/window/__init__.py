"""What a person sees: `viewer` (MuJoCo's window with a following camera, the sonar beams and
text overlaid), `teleop` (driving the robot by keyboard in it, and recording) and `render`
(offscreen pictures of a scene with the same beams)."""
