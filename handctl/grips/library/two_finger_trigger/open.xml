<?xml version="1.0" encoding="utf-8"?>
<Pregrasp version="1" name="two_finger_trigger open">
  <Digit1 iState="2" iVelocity="297" iStartTime="0" iSendTime="693"/>
  <Digit4 iState="2" iVelocity="297" iStartTime="0" iSendTime="1080"/>
  <Digit5 iState="2" iVelocity="297" iStartTime="0" iSendTime="1080"/>
</Pregrasp>
