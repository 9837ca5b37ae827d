<?xml version="1.0" encoding="utf-8"?>
<Pregrasp version="1" name="two_finger_trigger preshape">
  <Digit1 iState="1" iVelocity="297" iStartTime="0" iSendTime="297"/>
  <Digit2 iState="1" iVelocity="297" iStartTime="0" iSendTime="306"/>
  <Digit3 iState="1" iVelocity="297" iStartTime="0" iSendTime="306"/>
  <Digit6 iState="1" iVelocity="297" iStartTime="0" iSendTime="1296"/>
</Pregrasp>
