"""The ported firmware, modules named after the C files: main.c (start-up), Common.h (configuration,
hardware, one boot), SerialCOM.c, RobotControl.c, pwm.c (pure part and driver part), LED.c,
kinematic.c and Common.c. See docs/firmware.md."""
