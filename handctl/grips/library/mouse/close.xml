<?xml version="1.0" encoding="utf-8"?>
<Pregrasp version="1" name="mouse close">
  <Digit1 iState="1" iVelocity="297" iStartTime="0" iSendTime="772"/>
  <Digit3 iState="1" iVelocity="297" iStartTime="0" iSendTime="918"/>
  <Digit4 iState="1" iVelocity="297" iStartTime="0" iSendTime="756"/>
  <Digit5 iState="1" iVelocity="297" iStartTime="0" iSendTime="773"/>
</Pregrasp>
