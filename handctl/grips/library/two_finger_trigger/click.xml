<?xml version="1.0" encoding="utf-8"?>
<Pregrasp version="1" name="two_finger_trigger click">
  <Digit2 iState="1" iVelocity="297" iStartTime="0" iSendTime="408"/>
  <Digit3 iState="1" iVelocity="297" iStartTime="0" iSendTime="408"/>
  <Digit2 iState="2" iVelocity="297" iStartTime="908" iSendTime="400"/>
  <Digit3 iState="2" iVelocity="297" iStartTime="908" iSendTime="416"/>
</Pregrasp>
