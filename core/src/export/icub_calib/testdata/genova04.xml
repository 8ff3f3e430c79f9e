<?xml version="1.0" encoding="UTF-8" ?>
<!DOCTYPE devices PUBLIC "-//YARP//DTD yarprobotinterface 1.0//EN" "http://www.yarp.it/DTD/yarprobotinterfaceV1.0.dtd">
<!-- headcal test input, hand-written: it imitates the layout (indentation, tabs, comments,
     six joints) of robotology/robots-configuration iCubGenova04/calibrators/head-calib.xml
     (commit 05e8c9b); an iCub head with calibration type 3, calibrationZero of +-180 and tabs inside the rows. The numbers are made up. -->


    <device xmlns:xi="http://www.w3.org/2001/XInclude" name="head-calibrator" type="parametricCalibratorEth">
    
        <xi:include href="general.xml" />
        
        <group name="GENERAL">
            <param name="joints"> 6 </param> <!-- the number of joints of the robot part -->
            <param name="deviceName"> HeadV3_Calibrator </param> <!-- this name is used for high-level debug -->
        </group>

        <group name="HOME">
            <param name="positionHome">     0         0           0           0           0           0          </param>
            <param name="velocityHome">     10          10          10          10          10          10         </param>
        </group>

        <!-- joint logical number           0           1           2           3           4           5           -->
        <!-- joint name                 neck-pitch  neck-roll   neck-yaw    eyes-tilt   eyes-vers   eyes-verg   -->  <!-- j4 is right-eye, j5 is left-eye -->
        <group name="CALIBRATION">
        <param name="calibrationType">      3           3           3           3           5           5           </param>
        <param name="calibration1">   	    0	        0           0	        0	    3000        3000	    </param>
        <param name="calibration2">         0           0           0	        0           8192   	8192        </param>
        <param name="calibration3">     11111.08    22222.08    33333.92        44444.92    0    	0           </param>

        <param name="calibration4">         0           0           0           0            0          0           </param>
        <param name="calibration5">         0           0           0           0            0          0           </param>        
        
        <param name="calibrationZero">      180.0      -180.0       180.0       180.0       0           0           </param>
        <param name="calibrationDelta">     0.0         0.0         2.1        -6.0        -4.0        -8.0        </param>
       
        <param name="startupPosition">      0.0         0.0         0.0         0.0         0.0         0.0         </param>        
        <param name="startupVelocity">      10          10          20.0        20.0        20.0        20.0        </param>        
        <param name="startupMaxPwm">        3000        3000        3000        3000         0           0           </param>        
        <param name="startupPosThreshold">  90          90          2           2           2           2           </param>        
        </group> 

        <param name="CALIB_ORDER"> (0 1 2) (3) (4 5) </param> 

        <action phase="startup" level="10" type="calibrate">
            <param name="target">head-mc_wrapper</param>
        </action>

        <action phase="interrupt1" level="1" type="park">
            <param name="target">head-mc_wrapper</param>
        </action>

        <action phase="interrupt3" level="1" type="abort" />

    </device>

