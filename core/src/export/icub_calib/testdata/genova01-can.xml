<?xml version="1.0" encoding="UTF-8" ?>
<!DOCTYPE devices PUBLIC "-//YARP//DTD yarprobotinterface 1.0//EN" "http://www.yarp.it/DTD/yarprobotinterfaceV1.0.dtd">
<!-- headcal test input, hand-written: it imitates the layout of robotology/robots-configuration
     iCubGenova01/calibrators/head_calib.xml (commit 05e8c9b), a CAN iCub: device type
     parametricCalibrator, no calibrationDelta. The numbers are made up. -->


    <device xmlns:xi="http://www.w3.org/2001/XInclude" name="head_calibrator" type="parametricCalibrator">
        <xi:include href="general.xml" />

         <group name="GENERAL">
             <param name="joints"> 6 </param> 
             <param name="deviceName"> HeadV2_Calibrator </param>
         </group>

<!--USE THIS FOR ROBOT CALIBRATION-->
<group name="HOME">
<param name="positionHome">                       -30        0       0       0          0         0            </param>
<param name="velocityHome">                       10         10      10      10         10        10           </param>
</group>



<group name="CALIBRATION">
<param name="calibrationType">                    3          3       3       3          0         0            </param>
<param name="calibration1">                       2047.5     2047.5  2047.5  2047.5     900.0     900.0        </param>
<param name="calibration2">                       10.0       10.0    10.0    10.0       20.0      20.0         </param>
<param name="calibration3">                       1111.5     2222.5  3333.5  1234.5     0.0       0.0          </param>
<param name="startupPosition">                       0.0        0.0     0.0     0.0        0.0       0.0          </param>
<param name="startupVelocity">                       10.0       10.0    10.0    10.0       10.0      10.0         </param>
<param name="startupMaxPwm">                             130        130     0       0          0         0            </param>
<param name="startupPosThreshold">                   2          2       2       2          2         2            </param>
</group>

        <param name="CALIB_ORDER"> (0 1 2) (3) (4) (5) </param>
        
        <action phase="startup" level="10" type="calibrate">
            <param name="target">head_mc_wrapper</param>
        </action>

        <action phase="interrupt1" level="1" type="park">
            <param name="target">head_mc_wrapper</param>
        </action>

        <action phase="interrupt3" level="1" type="abort" />

    </device>

