<?xml version="1.0" encoding="utf-8"?>
<Pregrasp version="1" name="mouse click">
  <Digit2 iState="1" iVelocity="297" iStartTime="0" iSendTime="153"/>
  <Digit2 iState="2" iVelocity="297" iStartTime="653" iSendTime="150"/>
</Pregrasp>
