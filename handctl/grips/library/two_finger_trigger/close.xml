<?xml version="1.0" encoding="utf-8"?>
<Pregrasp version="1" name="two_finger_trigger close">
  <Digit1 iState="1" iVelocity="297" iStartTime="0" iSendTime="832"/>
  <Digit4 iState="1" iVelocity="297" iStartTime="0" iSendTime="1080"/>
  <Digit5 iState="1" iVelocity="297" iStartTime="0" iSendTime="1104"/>
</Pregrasp>
